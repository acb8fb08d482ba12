"""trot: a command-line mission runner for quadruped robots."""

__version__ = "0.1.0"
