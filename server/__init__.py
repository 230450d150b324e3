"""The FastAPI supervisor of the navigator process (next stage)."""
