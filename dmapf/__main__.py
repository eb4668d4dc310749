"""``python -m dmapf`` and the ``dmapf`` command (:func:`dmapf.app.cli`), with
jemalloc preloaded where the system has it (:mod:`dmapf.allocator`)."""
from dmapf.allocator import preload


def main() -> None:
    """Entry point of ``dmapf``: choose the heap allocator, then run :func:`dmapf.app.cli`."""
    preload()
    from dmapf.app import cli
    cli()


if __name__ == "__main__":
    main()
