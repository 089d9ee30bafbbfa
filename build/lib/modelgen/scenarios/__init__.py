"""Bundled scenario files (data), addressed by their file's stem; the schema is in README.md here."""
