"""The engine: the error budget, its horizontal statistics, the Monte Carlo check, voyages, where work runs,
and the linear model's validity range."""
