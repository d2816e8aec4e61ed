"""The ``flightlog`` command line: a thin layer over :mod:`flightlog`."""
