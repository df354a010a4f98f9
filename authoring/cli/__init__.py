"""Command-line tools that make shape maps; each is ``main(argv=None) -> int``."""
