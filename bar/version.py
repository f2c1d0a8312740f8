"""bar's version, in a module of its own so ``bar --version`` imports nothing else."""

__version__ = "0.1.0"
