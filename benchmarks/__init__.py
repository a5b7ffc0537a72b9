"""Benchmarks behind `opsynth bench`; each module has run() -> dict and prints JSON."""
