"""The engine: the error budget, its horizontal statistics, the Monte Carlo check, and where work runs."""
