"""Running the ECU on recorded logs: reading the log (``logsource``, ``candumpblocks``,
``frameblock``), its time line (``timeline``, ``blocktime``, ``phase``, ``cycles``) and the
replay loop (``runner``; offline on blocks of frames: ``batch``, ``feed``), its outputs
(``columns``, ``rows``, ``sinks``, ``numtext``, ``candump``) and what is judged from them
(``truth``, ``consistency``, ``coverage``, ``counters``). Another car's signals are mapped
onto the observer's inputs by ``tools.mapping``."""
