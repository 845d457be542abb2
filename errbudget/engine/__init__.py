"""The engine: budgets, horizontal statistics, Monte Carlo and voyages, built on the stochastic layer."""
