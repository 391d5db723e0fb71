"""The validation campaign: its laboratory (:mod:`bench.validation.lab`) and the published run's files."""
