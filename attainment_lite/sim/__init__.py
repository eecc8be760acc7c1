"""The simulator: the PyBullet world, the PID controller, one trial, the catalogue of
physical effects and the twin, the paper's phenomena as stated tests, and the
simulation chapter's figures.

Modules: ``world``, ``controller``, ``trial``, ``effects``, ``phenomena``, ``figures``.
PyBullet is imported on a world's first build, not by importing this package.
"""
