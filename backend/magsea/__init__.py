"""magsea: design studio and test-bench dashboard for magnetic non-linear SEAs."""

__version__ = "0.1.0"
