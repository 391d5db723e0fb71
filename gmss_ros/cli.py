"""Placeholder for the ``gmss`` command line (filled in by later issues)."""


def main() -> int:  # pragma: no cover - replaced
    print("gmss: not yet implemented")
    return 1
