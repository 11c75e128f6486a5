"""Shared pieces of the ebooster packages: typed parameter specs, scenarios, node helpers."""
