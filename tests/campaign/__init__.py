"""vecu campaign tests (a package, so the shared LocalCluster of conftest.py ends with them)."""
