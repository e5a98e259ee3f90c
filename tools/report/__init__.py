"""The paper-style report of a run: data in (``rundata``), the open-loop BO model (``openloop``),
scoring (``score``), figures (``figures``) and the page (``page``); ``build_report`` ties them."""
