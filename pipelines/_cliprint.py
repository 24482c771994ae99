"""What every ``gotpr`` command shares: the exit codes, printed tables, one-line errors.

Private to :mod:`pipelines.cli` (which re-exports ``NO_VALUE`` and the exit codes); the
command modules beside it import this one, never the CLI itself.
"""

from __future__ import annotations

import math
import sys

#: Exit codes: a user error; interrupted (by SIGINT or SIGTERM: inside a run Dagster
#: handles both alike, so which one it was is not known there).
EXIT_ERROR = 2
EXIT_INTERRUPTED = 130


#: How a printed table shows a figure that has no value (NaN: a group without rows, such as
#: the name-free rows of a set that has none, or no answer to measure); JSON has null.
NO_VALUE = "n/a"


def cell(value) -> str:
    """One cell of a printed table: floats to 6 significant digits, NaN as
    :data:`NO_VALUE`, None empty."""
    if value is None:
        return ""
    if isinstance(value, float):  # numpy's float64 too
        return NO_VALUE if math.isnan(value) else f"{value:.6g}"
    return str(value)


def print_frame(frame, fmt: str = "table") -> None:
    if fmt == "csv":
        frame.to_csv(sys.stdout, index=False)
    elif fmt == "json":
        print(frame.to_json(orient="records", force_ascii=False))
    else:
        from rich.console import Console
        from rich.table import Table
        from rich.text import Text

        # Cells are Text, never markup: data such as '[/x]' or '[b]' prints as it is.
        table = Table(show_lines=False)
        for col in frame.columns:
            table.add_column(Text(str(col)))
        for row in frame.itertuples(index=False):
            table.add_row(*(Text(cell(v)) for v in row))
        Console(width=200).print(table)


def one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__
