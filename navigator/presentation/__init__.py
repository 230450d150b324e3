"""How the navigator is shown: the one palette, field maps, and the rerun recordings."""
