"""Another car's log read as ours: the mapping of its DBC's signals onto the observer's inputs.

    file       the mapping file (TOML) read and checked: ``load_mapping`` -> ``Mapping``
    entry      one entry of it checked against the car's DBC: a linear map (``Source``)
    units      the units an entry (or a DBC) may give, their dimension and factor to SI
    dbcload    another car's DBC, loaded leniently (only the messages used must be sound)
    setup      the foreign side of a replay from the command line: DBC, mapping, parameters
    decode     vectorised decoding of another car's signals, one numpy pass per signal
    convert    another car's frames -> the ECU's input frames (our DBC, fresh E2E counters)
    series     the mapped inputs as 100 Hz series, without running the ECU
    check      the sign and scale checks of ``vecu mapping check`` (``evidence``: how much a
               log says about one relation)
    suggest    a first mapping drafted from a DBC's names and units (``vecu mapping suggest``)
    cars/      the shipped mappings (``--mapping subaru_motec``)

``tools.replay`` runs the ECU on the converted frames; nothing here runs the ECU.
"""
