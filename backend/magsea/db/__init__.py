"""magsea.db."""
