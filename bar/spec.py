"""The one base of every file schema in bar: :class:`StrictSpec`.

Every section of a robot file, a chart file, a controller's ``params`` and a policy's
metadata derives from it, so they all refuse the same things:

* an unknown key (``extra="forbid"``): a typo is an error, never a silently ignored setting;
* a non-finite number (``allow_inf_nan=False``): ``.inf``, ``.nan`` and their spellings;
* a boolean or a string where a number is expected. pydantic's lax mode turns ``true`` into
  ``1`` and ``"20"`` into ``20``; here every ``float`` and ``int`` is validated in strict
  mode, which refuses both. An integer stays valid for a float field (YAML ``500`` for a
  rate of 500.0 Hz); a float is not valid for an integer field (``substeps: 4.0``).

Only the number schemas are made strict: lists for tuples, strings for paths and enums,
mappings for nested models stay as pydantic's lax mode takes them, because that is how
YAML writes them.

It depends on pydantic only, so every layer (control, hardware, transport, safety, policy,
config, modes) can import it without an upward import.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, GetCoreSchemaHandler
from pydantic_core import CoreSchema

_NUMBER_SCHEMAS = frozenset({"float", "int"})


def strict_numbers(schema: Any) -> None:
    """Mark every float and int schema inside ``schema`` (a pydantic core schema) strict."""
    if isinstance(schema, dict):
        kind = schema.get("type")
        if isinstance(kind, str) and kind in _NUMBER_SCHEMAS:
            schema["strict"] = True
        for value in schema.values():
            strict_numbers(value)
    elif isinstance(schema, list):
        for value in schema:
            strict_numbers(value)


class StrictSpec(BaseModel):
    """Base of every schema: unknown keys, inf/nan and booleans-as-numbers are refused."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    @classmethod
    def __get_pydantic_core_schema__(
        cls, source: type[BaseModel], handler: GetCoreSchemaHandler
    ) -> CoreSchema:
        """pydantic's schema for the model, with its numbers strict (see the module doc)."""
        schema = handler(source)
        strict_numbers(schema)
        return schema
