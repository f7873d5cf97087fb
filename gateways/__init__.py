"""Gateways: processes that connect Wakefield's Zenoh world to outside protocols."""
