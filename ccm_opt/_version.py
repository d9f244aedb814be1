"""The version of ccm_opt, in one place (the package and the sweep manifests read it)."""

__all__ = ["__version__"]

__version__ = "0.1.0"
