"""Tables (Markdown + CSV) and small plotting helpers for evaluation reports."""

from __future__ import annotations

import csv
from pathlib import Path

from ..atomic import written


def fmt(value, digits: int = 4) -> str:
    if value is None:
        return "–"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def write_table(rows: list[dict], columns: list[str], stem: Path, title: str = "") -> str:
    """Write STEM.md and STEM.csv (each whole or not at all); returns the Markdown."""
    stem.parent.mkdir(parents=True, exist_ok=True)
    with written(stem.with_suffix(".csv")) as tmp, open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns)
        w.writeheader()
        for r in rows:
            w.writerow({c: r.get(c) for c in columns})
    lines = ([f"### {title}", ""] if title else []) + [
        "| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(fmt(r.get(c)) for c in columns) + " |" for r in rows]
    md = "\n".join(lines) + "\n"
    with written(stem.with_suffix(".md")) as tmp:
        tmp.write_text(md)
    return md


def save_figure(fig, png: Path, **kwargs) -> None:
    """``fig.savefig`` whole or not at all."""
    with written(png) as tmp:
        fig.savefig(tmp, **kwargs)
