"""Recall, latency and throughput on generated tiers and hand-written sets."""
