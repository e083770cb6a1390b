"""magsea.bench."""
