"""The dashboard's files (served at /); a package so that they install with helidyn_app."""
