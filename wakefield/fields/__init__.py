"""Environmental fields: water current, wind and waves as pure functions of (points, time).

Every field implements :class:`wakefield.fields.base.Field`; see ``docs/fields.md``.
"""

from wakefield.fields.base import Field, FieldInfo, SumField, check_points

__all__ = ["Field", "FieldInfo", "SumField", "check_points"]
