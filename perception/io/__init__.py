"""Readers and writers for sensor files and datasets."""
