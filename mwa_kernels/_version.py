"""The package version, in a module of its own: the writers of datasets and the study store record it, and
importing the package root for it would import every layer above theirs."""

__version__ = "0.1.0"
