"""vecu, the virtual ECU: the one package that pip installs (issue 26).

Its subpackages are ``vecu.ecu``, ``vecu.plant``, ``vecu.tools``, ``vecu.common`` and
``vecu.dbc``. Installed, they are folders of this package (pyproject's ``package-dir``). In the
repository they are the customer's top-level folders beside this one: there the repository's
root is on this package's path as well, so that a source tree on ``sys.path`` (an editable
install, ``PYTHONPATH=.``, a copy of the tree) imports its own folders.
"""

import os as _os

_here = _os.path.dirname(__file__)
if not _os.path.isdir(_os.path.join(_here, "ecu")):  # a source tree: ecu/ ... are beside vecu/
    __path__.append(_os.path.dirname(_here))
