"""rownav: vision-based navigation for agricultural robots in arable fields."""

import os

__version__ = "0.3.0"  # the one source of the version: pyproject.toml, --version, the API and the dashboard read it

# rerun warns once per file recorded without a footer; ours get it when they close
# (navigator.presentation.record.finalise_recording). Read when rerun is imported, so set here, first.
os.environ.setdefault("RUST_LOG", "warn,re_log_encoding::rrd::file_sink=error")
