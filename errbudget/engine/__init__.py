"""The engine: the error budget, its horizontal statistics, the Monte Carlo check, where work runs, and the
linear model's validity range."""
