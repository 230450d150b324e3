"""The supervisor's API, one router per concern: state and streams, control, recordings, field."""
