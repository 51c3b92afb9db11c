"""python -m data_gen --system {pendulum,double_pendulum,dc_motor} --out DIR --seed S"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from pathlib import Path

from whiten.data_gen import SIMULATED, generate_dataset
from whiten.data_gen.system import DEFAULT_SIZES, SPLITS


def parse_args(argv=None):
    p = argparse.ArgumentParser(
        prog="python -m data_gen",
        description="Simulate a system-identification dataset and write train/val/test_interp/"
        "test_extrap CSV files plus meta.json (parameters, seed, noise, excitation).",
    )
    p.add_argument("--system", required=True, choices=SIMULATED, help="which system to simulate")
    p.add_argument("--out", type=Path, help="output folder (default: data/<system>)")
    p.add_argument("--seed", type=int, default=0, help="random seed; same seed, same bytes")
    for split in SPLITS:
        p.add_argument(
            f"--{split.replace('_', '-')}-size",
            type=int,
            default=DEFAULT_SIZES[split],
            metavar="N",
            help=f"samples in {split}.csv (default {DEFAULT_SIZES[split]})",
        )
    p.add_argument("--no-noise", action="store_true", help="turn measurement noise off")
    p.add_argument(
        "--process-noise",
        type=float,
        default=0.0,
        metavar="SIGMA",
        help="pendulum: std (N m) of a random disturbance torque at every step, not recorded",
    )
    p.add_argument("--force", action="store_true", help="replace an existing output folder")
    return p.parse_args(argv)


def main(argv=None) -> int:
    args = parse_args(argv)
    out = args.out or Path("data") / args.system
    sizes = {s: getattr(args, f"{s}_size") for s in SPLITS}
    bad = [s for s, n in sizes.items() if n < 1]
    if bad:
        print(f"error: --{bad[0].replace('_', '-')}-size must be positive", file=sys.stderr)
        return 2
    if out.is_dir() and not any(out.iterdir()):
        out.rmdir()  # an empty folder holds nothing to lose
    if out.exists() and not args.force:
        print(f"error: {out} already exists; pass --force to replace it", file=sys.stderr)
        return 2
    start = time.perf_counter()
    tmp_old = None
    if out.exists():
        tmp_old = out.with_name(f".{out.name}.old")
        shutil.rmtree(tmp_old, ignore_errors=True)
        out.rename(tmp_old)
    try:
        generate_dataset(
            args.system,
            out,
            args.seed,
            sizes,
            noise=not args.no_noise,
            progress=True,
            process_noise=args.process_noise,
        )
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        if tmp_old is not None and not out.exists():
            tmp_old.rename(out)
        print(f"error: cannot write {out}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    if tmp_old is not None:
        shutil.rmtree(tmp_old, ignore_errors=True)
    print(f"wrote {out}/ ({sum(sizes.values())} samples) in {time.perf_counter() - start:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
