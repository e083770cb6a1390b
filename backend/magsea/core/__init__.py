"""The numeric core of magsea: pure numerics, no web, database or serial code."""
