"""Readers and writers of quadc's files: trajectory tables (CSV, MCAP) and atomic output."""
