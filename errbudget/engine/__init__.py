"""The engine: the error budget, its horizontal statistics, the Monte Carlo check, voyages, and where work runs."""
