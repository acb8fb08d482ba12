"""Backends: where joint commands go and robot state comes from (simulator or robot)."""
