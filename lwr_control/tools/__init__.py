"""What the command line runs besides one episode: teaching, datasets, evaluation, replay, benchmarks,
and the worker pool they share (parallel.py)."""
