"""Plots and reports (matplotlib, imported only here)."""
