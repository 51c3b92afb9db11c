"""The paper's published numbers (`paper_tables.csv`, package data): the one file that holds
them, read only to print them beside ours."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

PAPER_CSV = Path(__file__).resolve().parent / "paper_tables.csv"


def paper_rows(table: int) -> pd.DataFrame:
    if not PAPER_CSV.is_file():
        return pd.DataFrame()
    df = pd.read_csv(PAPER_CSV, dtype=str)
    return df[df["table"] == str(table)]
