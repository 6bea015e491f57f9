"""Command line (placeholder until the commands land)."""


def main(argv=None) -> int:
    return 0
