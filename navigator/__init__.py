"""rownav: vision-based navigation for agricultural robots in arable fields."""

__version__ = "0.1.0"
