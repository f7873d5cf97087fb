"""Rerun viewer gateway: a world's Zenoh topics logged to a Rerun recording (docs/viewer.md)."""
