"""The benchmarks' fields: the presets and the three made for the benchmarks (``scripts/fields/``),
by name, as ``rownav trial --field`` takes them."""

from __future__ import annotations

from pathlib import Path

SCRIPT_FIELDS = Path(__file__).resolve().parent.parent / "scripts" / "fields"
BENCH_FIELDS = {
    "paper-sugar-beet": "paper-sugar-beet",
    "weedy": "weedy",
    "gappy": "gappy",
    "curved": "curved",
    "narrow-short": str(SCRIPT_FIELDS / "narrow-short.toml"),
    "wide-long": str(SCRIPT_FIELDS / "wide-long.toml"),
    "long-rows": str(SCRIPT_FIELDS / "long-rows.toml"),
    "tramlines": "tramlines",
}
