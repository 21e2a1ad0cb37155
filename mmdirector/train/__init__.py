"""Training loop, evaluation, figures, and the named agent configurations."""
