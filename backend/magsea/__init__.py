"""magsea: design studio and test-bench dashboard for magnetic non-linear series elastic actuators."""

__version__ = "0.1.0"
