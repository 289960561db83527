"""Gaits: walking, climbing and crawling (paper §IV) and configuration switches (§III)."""
