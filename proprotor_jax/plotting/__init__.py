"""Figures (matplotlib, Agg). Physics modules never import this package."""
