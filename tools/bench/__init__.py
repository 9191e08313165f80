"""Benchmarks behind `ltlswarm bench NAME`, each beside a baseline measured in the same run."""
