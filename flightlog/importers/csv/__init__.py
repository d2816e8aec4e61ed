"""CSV files: the canonical layout, any layout through a column map, and PlotJuggler exports.

- :mod:`.canonical` -- the registered importer (``IMPORTER``) and the canonical layout
  (SPEC section 4);
- :mod:`.mapping` -- any layout, read through a TOML column/unit map;
- :mod:`.plotjuggler` -- PlotJuggler-style wide CSVs, one column per message field.
"""
