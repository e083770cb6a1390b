"""magsea.api."""
