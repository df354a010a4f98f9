"""The choices the sketch tools accept (light: the CLI's --help imports only this)."""

MODES = ("auto", "silhouette", "lines")
FILL_RULES = ("nonzero", "evenodd")
SOLVERS = ("auto", "amg", "direct")
