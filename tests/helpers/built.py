"""Small built inputs: a lateral histogram of rows, and whether an address is loopback."""

from __future__ import annotations

import numpy as np


def lateral_histogram(masses: dict[float, float]) -> np.ndarray:
    from navigator.perception.spacing import BIN_M, EXTENT_M

    h = np.zeros(int(round(2 * EXTENT_M / BIN_M)))
    for lateral, mass in masses.items():
        h[int((lateral + EXTENT_M) / BIN_M)] += mass
    return h


def loopback(ip: str) -> bool:
    import ipaddress

    addr = ipaddress.ip_address(ip)
    return (getattr(addr, "ipv4_mapped", None) or addr).is_loopback
