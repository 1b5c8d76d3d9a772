"""File output for ``crackvision``: the shared write path (:mod:`_crackscale_io`)."""

from _crackscale_io import (atomic_output, make_readable, to_jsonable,  # noqa: F401
                            write_json_atomic, write_text_atomic)
