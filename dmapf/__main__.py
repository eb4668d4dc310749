"""``python -m dmapf``: the ``dmapf`` command (:func:`dmapf.app.cli`)."""
from dmapf.app import cli

if __name__ == "__main__":
    cli()
