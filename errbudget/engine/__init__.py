"""The engine: budget, horizontal statistics, Monte Carlo, and the linear model's validity range."""
