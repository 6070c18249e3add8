"""Worlds: grid worlds and the crawler, their model tables and their samplers."""
