"""Row switching: the paper's seven-state manoeuvre (``machine``) in three legs (``legs``), the
row's end it drives to (``row_end``), what it is told and answers (``plan``), its two motions
(``commands``), and its supervision across switches (``supervisor``)."""
