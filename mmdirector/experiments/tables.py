"""A table written three ways from the same rows: markdown, CSV (raw numbers) and HTML."""
from __future__ import annotations

import csv
import html
import math


def fmt(v) -> str:
    """Display form: 3 decimals for floats, an en dash for missing (None / nan)."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.3f}"
    return str(v)


def count(n: int, noun: str) -> str:
    """'1 run', '2 runs'."""
    return f"{n} {noun}{'' if n == 1 else 's'}"


def raw(v):
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    return v


class Table:
    """header: column names; rows: lists of values (display) ; csv_rows/csv_header: the raw form
    (default: the same rows)."""

    def __init__(self, header: list, rows: list, csv_header: list | None = None, csv_rows: list | None = None):
        self.header, self.rows = header, rows
        self.csv_header = csv_header or header
        self.csv_rows = csv_rows if csv_rows is not None else rows

    def markdown(self) -> str:
        lines = ["| " + " | ".join(self.header) + " |", "|" + "---|" * len(self.header)]
        lines += ["| " + " | ".join(fmt(v).replace("|", "/") for v in row) + " |" for row in self.rows]
        return "\n".join(lines) + "\n"

    def write_csv(self, path: str):
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(self.csv_header)
            for row in self.csv_rows:
                w.writerow([raw(v) for v in row])

    def html(self) -> str:
        head = "".join(f"<th>{html.escape(str(h))}</th>" for h in self.header)
        body = "".join("<tr>" + "".join(f"<td>{html.escape(fmt(v))}</td>" for v in row) + "</tr>" for row in self.rows)
        return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"
