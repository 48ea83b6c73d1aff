"""The ``snakewarp`` command-line application."""
