"""Shared test helpers: the paper's chambers and chains, synthetic data from closed forms."""
