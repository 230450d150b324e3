"""Behaviours: the seven-state row switching manoeuvre and the field-scale loop around it."""
