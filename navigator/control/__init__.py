"""Controllers: PID and image-based visual servoing along a crop row."""
