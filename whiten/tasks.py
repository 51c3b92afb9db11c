"""From a system's data to what one training run needs: Keras arrays and an evaluation function.

    task = make_task(cfg)                             # or image_task(cfg) for cifar10
    model.fit(**task.fit_data(seed, batch_size), validation_data=(task.xv, task.yv))
    metrics = task.evaluate(task.scored(model), run_folder)  # {split: metrics}, as in metrics.json

Each time-series formulation (window, onestep, simulation) has the same two halves:
`TASKS[name](cfg, system, frames)` here, its training data and its evaluation; and
`formulations.PREDICTORS[name](cfg, system, model, normalization)`, a trained Keras model with
its normalization.json as `evaluate` scores it. Training (`Task.scored`), predict.py and the
Python API all load a model through that one function.

Time series (a built-in system, or a CSV log: `data_gen.csv_log`): windows per split
(`data_gen.windows`), the normalizer fitted on training data only,
every `train_stride`-th training window (the profile's); a log with more training windows than
`STREAM_ABOVE` (or `--stream on`) trains from `streaming.WindowBatches`, which cuts each batch
from the series instead of holding every window. Images: the paper's 80/20 split of the
CIFAR-10 training images, with fixed input noise for the denoising variant.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from whiten import diagnostics, evaluate, formulations
from whiten.data_gen import (
    SIMULATED,
    SYSTEMS,
    DataError,
    cifar10,
    csv_log,
    generate_dataset,
    load_splits,
)
from whiten.data_gen.windows import (
    Normalizer,
    arrays,
    make_windows,
    segments,
    series_of,
    window_starts,
)
from whiten.models import MODELS
from whiten.recipe import CSV, NOISE_SEED, STREAM_ABOVE, Config


@dataclass
class Task:
    """What one run needs from its data: Keras arrays, and how to evaluate a trained model."""

    x: np.ndarray | None  # training inputs; None when they are streamed
    y: np.ndarray | None
    xv: np.ndarray
    yv: np.ndarray
    outputs: list
    normalization: dict
    evaluate: Callable  # evaluate(model, folder) -> {split: metrics}; may write files into folder
    series: dict | None = None  # time series: the splits, the system, the Normalizer (for peers)
    build: Callable | None = None  # build(builder, model_cfg) -> keras.Model; None: the default
    stream: object | None = None  # streaming.WindowBatches of the training windows, or None
    refine: Callable | None = None  # refine(model) -> the second stage's model (--rollout), or None

    @property
    def n_train(self) -> int:
        return len(self.y) if self.stream is None else int(self.stream.start.size)

    def model(self, builder, model_cfg):
        if self.build:
            return self.build(builder, model_cfg)
        shapes = self.stream.shapes if self.stream else (self.x.shape[1:], self.y.shape[1:])
        return builder(model_cfg, *shapes)

    def fit_data(self, seed: int, batch_size: int) -> dict:
        """The training part of `model.fit`'s arguments for one run (`callbacks` to add)."""
        if self.stream is None:
            return {"x": self.x, "y": self.y, "batch_size": batch_size, "shuffle": True,
                    "callbacks": []}  # fmt: skip
        from whiten import streaming

        self.stream.batch_size = batch_size
        order = streaming.EpochOrder(self.stream, seed)
        return {"x": self.stream, "shuffle": False, "callbacks": [order]}

    def scored(self, model):
        """The trained model as `evaluate` scores it (`formulations.scored_model`); an image
        model as it is."""
        if self.series is None:
            return model
        cfg, system = self.series["cfg"], self.series["system"]
        return formulations.scored_model(cfg, system, model, self.normalization)[0]


def ensure_data(cfg: Config, progress: bool = True, given: dict | None = None):
    """`(System, {split: DataFrame})`: the system's record and splits, generating a simulated
    dataset on first use (never overwriting); a CSV log's record is made from the log (its
    files, or the frames `given` in memory: `csv_log.load`), which must hold one window per
    split, and every part but the training one the windows its residual tests need
    (`evaluate.MIN_WINDOWS`)."""
    if cfg.system == CSV:
        system, frames = csv_log.load(cfg.log_spec, given)
        csv_log.check_length(cfg.log_spec, frames, cfg.lb + cfg.lf)
        csv_log.check_windows(
            cfg.log_spec.name,
            frames,
            system.dt,
            cfg.lb,
            cfg.lf,
            evaluate.MIN_WINDOWS,
            ", or a smaller --lb / --lf",
        )
        return system, frames
    path = cfg.data_path
    if cfg.system in SIMULATED and not path.exists():
        print(
            f"generating {path}/ (first use; python -m data_gen --system {cfg.system})", flush=True
        )
        generate_dataset(
            cfg.system, path, seed=0, progress=progress, process_noise=cfg.process_noise
        )
    if cfg.system not in SIMULATED:
        return SYSTEMS[cfg.system], load_splits(cfg.system, path)
    return SYSTEMS[cfg.system], load_splits(cfg.system, path, process_noise=cfg.process_noise)


def make_task(cfg: Config, given: dict | None = None) -> Task:
    """The task of one formulation's config; `given`: a CSV log's frames in memory, by role
    (data, val, test), in place of its files."""
    if cfg.image:
        return image_task(cfg)
    system, frames = ensure_data(cfg, not cfg.quiet, given)
    return TASKS[formulations.kind(cfg)](cfg, system, frames)


def simulation_task(cfg: Config, system, frames: dict) -> Task:
    """The simulation formulation (`simulation.py`): windows of lb look-back rows and T = --horizon
    simulated steps for training and early stopping, normalized like the lf-step windows of
    `time_series_task` (the same Normalizer), on which it is evaluated with every other model."""
    from whiten import simulation

    base = time_series_task(cfg, system, frames)
    profile, norm = cfg.profile_settings, base.series["norm"]
    spec = simulation.training_spec(cfg.spec, cfg.horizon)
    arrays_of = {}
    for split in ("train", "val"):
        df = frames[split]
        longest = max(b - a for a, b in segments(df["t"].to_numpy(), system.dt))
        if longest < spec.lb + spec.lf:
            raise DataError(
                f"{split}: its longest episode has {longest} samples; --lb {spec.lb} + --horizon "
                f"{spec.lf} = {spec.lb + spec.lf} are needed ({spec.lb + spec.lf - longest} short)"
            )
        w = make_windows(df, system.inputs, system.outputs, system.dt, spec, cfg.relative(system))
        x_split, y_split = arrays(w, norm, spec)
        arrays_of[split] = (simulation.with_horizon_rows(x_split, spec.lb, spec.lf), y_split)
    x, y = arrays_of["train"]  # every window (deepSI's subsections): not the profile's stride
    if profile.max_train_windows:
        x, y = x[: profile.max_train_windows], y[: profile.max_train_windows]
    xv, yv = arrays_of["val"]
    if profile.max_eval_windows:
        xv, yv = xv[: profile.max_eval_windows], yv[: profile.max_eval_windows]
    n_out, n_u = len(system.outputs), len(system.inputs)

    def build(builder, model_cfg):
        return simulation.build_simulation(cfg.lb, n_out, n_u, cfg.nx, cfg.width)

    return Task(x, y, xv, yv, base.outputs, base.normalization, base.evaluate, base.series, build)


def one_step_task(cfg: Config, system, frames: dict) -> Task:
    """The one-step formulation (`onestep.py`): sequences of lf teacher-forced one-step samples
    for training; evaluated on the windows of `time_series_task`, run recursively."""
    from whiten import onestep

    base = time_series_task(cfg, system, frames)
    profile = cfg.profile_settings
    rel = cfg.relative(system)
    mask = np.array([o in rel for o in system.outputs])
    stream = None
    try:
        if streamed(cfg, frames["train"]):
            from whiten import streaming

            y, u, _ = series_of(frames["train"], system.inputs, system.outputs, rel)
            start = onestep.sequence_starts(frames["train"], system, cfg.lb, cfg.lf)
            start = start[:: profile.train_stride][: profile.max_train_windows]
            scaler = streaming.fit_sequence_scaler(y, u, mask, start, cfg.lb, cfg.lf)
            cut = streaming.sequence_batch(y, u, mask, scaler, cfg.lb, cfg.lf)
            stream = streaming.WindowBatches(start, cut, cfg.resolved.batch_size)
            shapes = stream.shapes
        else:
            xr, yr = onestep.sequences(frames["train"], system, rel, cfg.lb, cfg.lf)
            xr, yr = xr[:: profile.train_stride], yr[:: profile.train_stride]
            if profile.max_train_windows:
                xr, yr = xr[: profile.max_train_windows], yr[: profile.max_train_windows]
            scaler = onestep.OneStepScaler.fit(xr, yr, len(system.outputs))
            shapes = (xr.shape[1:], yr.shape[1:])
        xvr, yvr = onestep.sequences(frames["val"], system, rel, cfg.lb, cfg.lf)
    except ValueError as exc:
        raise DataError(str(exc)) from None
    if profile.max_eval_windows:
        xvr, yvr = xvr[: profile.max_eval_windows], yvr[: profile.max_eval_windows]

    def build(builder, model_cfg):
        core = builder(model_cfg, shapes[0][1:], (1, shapes[1][-1]))
        if cfg.arx_linear and builder is MODELS["mlp"]:  # fitted on the same training samples
            onestep.fix_linear(core, *onestep.least_squares_linear(_batches(stream, x, y)))
        return onestep.sequence_model(core, cfg.lf)

    def refine(model):  # --rollout: the same network on its own recursive predictions
        return onestep.rollout_model(onestep.core_of(model), cfg.lf, scaler, mask)

    normalization = {"windows": base.normalization, "one_step": scaler.to_dict()}
    x, y = (None, None) if stream else (scaler.inputs(xr), scaler.targets(yr))
    xv, yv = scaler.inputs(xvr), scaler.targets(yvr)
    task = Task(
        x, y, xv, yv, base.outputs, normalization, base.evaluate, base.series, build, stream
    )
    task.refine = refine if cfg.rollout else None
    return task


FIT_BATCH = 4096  # samples cut at a time from a streamed series for a fit over all of them


def _batches(stream, x, y):
    """The training samples `(x, y)` in batches: the arrays, or cut from the series when they
    are streamed (in their order, not an epoch's)."""
    if stream is None:
        return [(x, y)]
    n, size = stream.start.size, FIT_BATCH
    return (stream.cut(stream.start[i : i + size]) for i in range(0, n, size))


def time_series_task(cfg: Config, system, frames: dict) -> Task:
    """Windows per split, the normalizer (training data only), Keras arrays."""
    profile = cfg.profile_settings
    spec = cfg.spec
    windows, stream = {}, None
    for split, df in frames.items():
        try:
            if split == "train" and streamed(cfg, df):  # only the start rows
                start, _ = window_starts(df["t"].to_numpy(), system.dt, spec)
                continue
            windows[split] = make_windows(
                df, system.inputs, system.outputs, system.dt, spec, cfg.relative(system)
            )
        except ValueError as exc:
            raise DataError(f"{split}: {exc}") from None
    if "train" not in windows:
        from whiten import streaming

        y_s, u_s, rel = series_of(
            frames["train"], system.inputs, system.outputs, cfg.relative(system)
        )
        norm = streaming.fit_normalizer(y_s, u_s, start, spec, rel)
        start = start[:: profile.train_stride][: profile.max_train_windows]
        cut = streaming.window_batch(y_s, u_s, rel, norm, spec)
        stream = streaming.WindowBatches(start, cut, cfg.resolved.batch_size)
        x = y = None
    else:
        train = windows["train"]
        u_train = (
            frames["train"][list(system.inputs)].to_numpy(float)
            if system.inputs
            else np.zeros((1, 0))
        )
        norm = Normalizer.fit(train.y_next, u_train)
        x, y = arrays(train, norm, spec)
        x, y = x[:: profile.train_stride], y[:: profile.train_stride]
        if profile.max_train_windows:
            x, y = x[: profile.max_train_windows], y[: profile.max_train_windows]
    xv, yv = arrays(windows["val"], norm, spec)
    if profile.max_eval_windows:
        xv, yv = xv[: profile.max_eval_windows], yv[: profile.max_eval_windows]

    prewhiten = [diagnostics.prewhitening_filter(frames["train"][c].to_numpy(float))
                 for c in system.inputs]  # fmt: skip

    def evaluate_all(model, folder):
        return {
            split: evaluate.evaluate_split(
                model,
                w,
                frames[split],
                norm,
                spec,
                system.inputs,
                system.outputs,
                cfg.relative(system),
                cfg.score_lags,
                cfg.free_run_steps,
                profile.max_eval_windows,
                prewhiten=prewhiten or None,
            )
            for split, w in windows.items()
            if split != "train"
        }

    series = {"frames": frames, "system": system, "norm": norm, "windows": windows, "cfg": cfg}
    return Task(
        x, y, xv, yv, list(system.outputs), norm.to_dict(), evaluate_all, series, stream=stream
    )


def streamed(cfg: Config, train) -> bool:
    """Whether the training windows are streamed (`--stream`; auto: a training part of more
    than `STREAM_ABOVE` samples)."""
    if cfg.stream == "auto":
        return len(train) > STREAM_ABOVE
    return cfg.stream == "on"


def image_task(cfg: Config) -> Task:
    """CIFAR-10: the paper's 80/20 split of the training images, the 10,000 test images, pixels in
    [0, 1]; with --noise, inputs get fixed Gaussian noise (clipped to [0, 1]), targets stay clean.
    """
    profile = cfg.profile_settings
    data = cifar10.load(cfg.cifar_dir, cfg.allow_unverified_pickle)
    order = np.random.default_rng(0).permutation(len(data["x_train"]))
    cut = int(round(0.8 * len(order)))
    idx = {"train": order[:cut], "val": order[cut:]}
    if profile.max_train_windows:
        idx["train"] = idx["train"][: profile.max_train_windows]
    if profile.max_eval_windows:
        idx["val"] = idx["val"][: profile.max_eval_windows]
    clean = {k: data["x_train"][v].astype(np.float32) / 255.0 for k, v in idx.items()}
    test = data["x_test"].astype(np.float32) / 255.0
    clean["test"] = test[: profile.max_eval_windows] if cfg.profile == "smoke" else test

    def noisy(split, x):
        if not cfg.noise:
            return x
        rng = np.random.default_rng([NOISE_SEED, ("train", "val", "test").index(split)])
        return np.clip(x + cfg.noise * rng.standard_normal(x.shape), 0.0, 1.0).astype(np.float32)

    inputs = {k: noisy(k, v) for k, v in clean.items()}
    source = data["source"]

    def evaluate_all(model, folder):
        out = {}
        for split in ("val", "test"):
            # the 2-D Ljung-Box score at its default K = 2 for every run, as the tables say
            metrics, pred = evaluate.evaluate_images(model, inputs[split], clean[split])
            out[split] = {**metrics, "data_source": source}
            if split == "test":  # eight fixed test images for the Figure 4 grid
                np.savez_compressed(
                    folder / "samples.npz",
                    clean=clean[split][:8],
                    input=inputs[split][:8],
                    reconstruction=pred[:8],
                )
        return out

    norm = {
        "pixels": "x / 255",
        "noise_sigma": cfg.noise,
        "noise_seed": NOISE_SEED,
        "data_source": source,
    }
    return Task(
        inputs["train"], clean["train"], inputs["val"], clean["val"], ["rgb"], norm, evaluate_all
    )


# A time-series formulation's training half; its scoring half is formulations.PREDICTORS[name].
TASKS = {"window": time_series_task, "onestep": one_step_task, "simulation": simulation_task}
