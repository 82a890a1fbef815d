"""Runs: the methods registry, the runner and its cache, the executors (local, Slurm), file integrity, the built-in scenes and their run settings, the homogeneity runs."""
