"""crackvision: from a micrograph of a dried packing to the crack network, L_c, clusters and N."""

__all__: list[str] = []
