"""magsea.api.routes."""
