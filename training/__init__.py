"""Training of the crop-row network: outside the package the robot runs, so that serving never
imports it (nor PyTorch). ``rownav train`` and the benchmarks that export weights use it."""
