"""Small example models, written with the public API, used by ``modelgen example`` and the README."""
