"""Zenoh plumbing shared by services and gateways: sessions, field queryables and proxies.

Models never import this package; services and gateways do.
"""

from wakefield.transport.fields import RemoteField, serve_field
from wakefield.transport.session import open_session, zenoh_config

__all__ = ["RemoteField", "open_session", "serve_field", "zenoh_config"]
