"""Recorded field data as a robot: the recordings (bags, videos, images), the shadow robot that
plays them to the navigator, and the ``replay`` robot kind."""
