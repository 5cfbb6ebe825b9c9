"""A device-side copy of a set of fields in one launch (the engine's state kept before a step, to go back to
if that step overflows a capacity)."""
import taichi as ti


@ti.kernel
def copy_fields(pairs: ti.template()):
    """Copy each pair's first field into its second (fields of equal shape)."""
    for k in ti.static(range(len(pairs))):
        for idx in ti.grouped(pairs[k][0]):
            pairs[k][1][idx] = pairs[k][0][idx]
