"""The parts of the playground soak, one job per module (``python bench/soak.py`` runs it)."""
