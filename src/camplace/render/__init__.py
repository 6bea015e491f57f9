"""Pictures and HTML reports for people: :mod:`.plots` (the maps, plan views and bar
charts) and :mod:`.report` (self-contained HTML pages from the Jinja2 templates in
``templates/``).

The only importers of matplotlib and Jinja2 (a contract checks it); the commands import
this package when they draw, so commands that do not never pay for it.
"""
