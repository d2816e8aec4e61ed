"""The interactive report, ``interactive.html``: every time figure zoomable, in one file.

- :mod:`.render` -- the page drawn with bokeh (``write_interactive``, ``render_interactive``);
- :mod:`.job` -- the page written beside the figures, by a forked child for long runs;
- :mod:`.data` -- every drawn signal of a run, at several resolutions;
- :mod:`.panels` -- the report's time figures as sections of linked panels;
- :mod:`.view3d` -- the 3-D trajectory section;
- :mod:`.page` and :mod:`.js` -- the page around the plots and its scripts.

Nothing here is imported with the package: bokeh loads only when a page is drawn.
"""
