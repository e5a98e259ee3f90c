"""Looking at traffic: log files in and out (``logio``), per-frame decoding with the E2E verdict
(``decoder``), the candump-style line (``lines``) and the live table (``table``)."""
