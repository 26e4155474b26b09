"""Benchmarks: speed and memory as ratios against real peers measured in the same run."""
