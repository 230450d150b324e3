"""The supervisor: FastAPI around the navigator child process, the channel between them,
the operator dashboard's API and streams, and the viser and rerun views."""
