"""What the tests share: built images and detections, a navigator process that hangs, the
browser, and the switch machine on an ideal robot."""
