"""``vecu identify``: the ekf mode's ``[estimator]`` section, calibrated from runs with truth.

Data (one table per run, ``table.RunTable``: the measured inputs the ECU decodes and the
plant's truth, one row per 10 ms cycle) comes from simulated scenarios (``simulate``) or from
candump logs with truth frames (``logsource``); the training and test sets are declared in
``sets`` (the accuracy bench reads them too). The fits, one module each, each stating its
model and method in its docstring:

    suspension   roll and pitch filters (frequency, damping, gradient)
    loads        the load model's 11 coefficients per wheel (c0: the static loads) and the
                 heave filter's frequency and damping
    static       static axle loads, and the mass, CG position, CG height and roll-stiffness
                 share the load model implies (reported, for the user's checks)
    tire         the 17 keys of [estimator.tire] (bounded least squares)
    split        brake balance and drive split (truth torques)
    radius       rolling radius (free-rolling stretches; a check of the base file)
    sensors      the ABS age and whether the IMU reads the gravity of roll and pitch
    filters      the ECU's suspension filter as a linear filter over a run (used by the fits)

``pipeline`` runs them in order and scores every model part on the training and the test set
(``evaluate``); ``section`` maps the results to the TOML keys (``tomlout`` formats them),
``write`` checks and writes the file, ``report`` prints the tables and builds the JSON.
"""
