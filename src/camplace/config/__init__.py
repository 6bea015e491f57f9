"""The config schema: every key of a lab file, a layout file and the command line, declared once."""
