"""The feasibility checker: one check per module, each returning structured violations."""
