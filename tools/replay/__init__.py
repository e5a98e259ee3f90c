"""Running the ECU on recorded logs: cycle grouping (``cycles``), the mapping of another car's
signals onto the observer's inputs (``mapping``, ``convert``) and the replay loop (``runner``;
offline on blocks of frames: ``logsource``, ``blocktime``, ``batch``, ``feed``)."""
