"""What every layer shares: geometry on the ground and in the camera, the typed messages and
events, the clocks and the data paths."""
