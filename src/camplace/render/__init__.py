"""Pictures and HTML reports for people: the only importers of matplotlib and Jinja2."""
