"""The navigator run offline, without the supervisor: field trials, Ray sweeps, and the replay
of recorded bags and videos."""
