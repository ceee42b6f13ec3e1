"""Jinja2 templates of pspb_codegen (a package only so that installs ship and find them)."""
