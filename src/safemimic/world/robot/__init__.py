"""The PAL TIAGo++ robot: figures, MuJoCo model built in code, the ``Robot`` interface."""
