"""The controller: pure computation, state in, joint commands out.

Nothing in this package touches PyBullet, sockets or files, so the same code drives the
simulator and the robot. Hot paths use plain floats: on 3-vectors they are ~25x faster than
NumPy calls.
"""
