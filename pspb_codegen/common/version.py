"""The package version: a leaf module, so that what records it (the build cache, the
generated headers, the report) does not import the package above it."""

__version__ = "0.1.0"
