"""The learning agents (registry.py: every one by name) and their modules, one package each."""
