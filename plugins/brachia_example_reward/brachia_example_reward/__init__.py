"""An example third-party reward plugin for brachia (entry-point group ``brachia.rewards``)."""
