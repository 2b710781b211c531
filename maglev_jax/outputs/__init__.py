"""What a run returns and what is computed from it (MODEL.md section 6):
the :class:`~maglev_jax.outputs.response.Response`, the metrics and their
registry of names and units, and the ride-comfort standards."""
