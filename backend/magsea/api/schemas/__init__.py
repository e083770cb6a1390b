"""magsea.api.schemas."""
