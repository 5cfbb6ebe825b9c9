"""Disks into the key buffers: pebbles bucketed into horizontal strips, then each strip drawn by one thread,
either as supersamples into ``sample_key`` or by analytic edge coverage at 1x into ``pixel_key``."""
import taichi as ti

from workbench.render.raster.layout import AA_INSIDE, CHUNK, F32, _work_item


@ti.kernel
def bucket_pebbles(
    live: ti.types.ndarray(dtype=ti.i32, ndim=1),  # (P,) pebbles to draw
    position: ti.types.ndarray(dtype=ti.f64, ndim=2),  # (N,2) world, metres
    radius: ti.types.ndarray(dtype=ti.f64, ndim=1),  # (N,) metres
    pebble_owner: ti.types.ndarray(dtype=ti.i32, ndim=1),  # (N,) particle of each pebble
    xmin: ti.f64,
    ymax: ti.f64,
    to_samples: ti.f64,  # samples per metre
    min_radius: ti.f32,  # samples: tiny seeds stay visible
    strip_rows: ti.i32,
    span: ti.i32,  # most strips one pebble reaches
    count: ti.types.ndarray(dtype=ti.i32, ndim=1),  # (S+1,) scratch
    center: ti.types.ndarray(dtype=ti.f32, ndim=2),  # (P,2) out: sample units, y down, grouped by strip
    out_radius: ti.types.ndarray(dtype=ti.f32, ndim=1),  # (P,) out
    owner: ti.types.ndarray(dtype=ti.i32, ndim=1),  # (P,) out
    strip_first: ti.types.ndarray(dtype=ti.i32, ndim=1),  # (S,) out: strip j draws first[j]..last[j]-1
    strip_last: ti.types.ndarray(dtype=ti.i32, ndim=1),
):
    """Counting sort of the pebbles by the first strip they reach (serial: a few passes over P, which costs
    less than the same sort on the host; the order is stable, so frames are reproducible). Strip j then draws
    the buckets j - span + 1 .. j, every pebble that reaches it."""
    strips = strip_first.shape[0]
    ti.loop_config(serialize=True)
    for b in range(strips + 1):
        count[b] = 0
    ti.loop_config(serialize=True)
    for k in range(live.shape[0]):
        count[_first_strip(live[k], position, radius, ymax, to_samples, min_radius, strip_rows, strips)] += 1
    total = 0
    ti.loop_config(serialize=True)
    for b in range(strips):  # count -> start of each bucket
        n = count[b]
        count[b] = total
        total += n
    count[strips] = total
    ti.loop_config(serialize=True)
    for j in range(strips):
        strip_first[j] = count[ti.max(j - span + 1, 0)]
        strip_last[j] = count[j + 1]
    ti.loop_config(serialize=True)
    for k in range(live.shape[0]):
        p = live[k]
        b = _first_strip(p, position, radius, ymax, to_samples, min_radius, strip_rows, strips)
        slot = count[b]
        count[b] = slot + 1
        center[slot, 0] = ti.cast((position[p, 0] - xmin) * to_samples, ti.f32)
        center[slot, 1] = ti.cast((ymax - position[p, 1]) * to_samples, ti.f32)
        out_radius[slot] = ti.max(ti.cast(radius[p] * to_samples, ti.f32), min_radius)
        owner[slot] = pebble_owner[p]


@ti.func
def _first_strip(p: ti.i32, position: ti.template(), radius: ti.template(), ymax: ti.f64, to_samples: ti.f64,
                 min_radius: ti.f32, strip_rows: ti.i32, strips: ti.i32) -> ti.i32:
    top = (ymax - position[p, 1]) * to_samples - ti.max(radius[p] * to_samples, ti.cast(min_radius, ti.f64)) - 1.0
    return ti.cast(ti.min(ti.max(ti.floor(top / strip_rows), 0.0), strips - 1.0), ti.i32)


@ti.kernel
def rasterise_disks(
    center: ti.types.ndarray(dtype=ti.f32, ndim=2),  # (P,2) in sample units, y down, grouped by strip
    radius: ti.types.ndarray(dtype=ti.f32, ndim=1),  # (P,) in sample units
    owner: ti.types.ndarray(dtype=ti.i32, ndim=1),  # (P,) particle index (higher is drawn on top)
    strip_first: ti.types.ndarray(dtype=ti.i32, ndim=1),  # (S,) strip j draws pebbles first[j]..last[j]-1
    strip_last: ti.types.ndarray(dtype=ti.i32, ndim=1),
    strip_rows: ti.i32,  # sample rows per strip
    edge_band: ti.f32,  # width of the outline band, sample units
    width: ti.i32,  # sample columns
    height: ti.i32,  # sample rows
    lanes: ti.i32,  # see _work_item
    key: ti.types.ndarray(dtype=ti.i32, ndim=1),  # (height*width,) row-major: sample_key, or pixel_key
    analytic: ti.template(),  # True: the 1x path into pixel_key; False: samples into sample_key
):
    """Each horizontal strip of samples is owned by one thread, which draws every pebble reaching into it
    (clipped to its rows). No two threads write the same sample, so a plain max is race-free and the
    result is deterministic without atomics.

    The 1x path (``analytic``) keeps one key per pixel with the disk's coverage of that pixel,
    clamp(r + 1/2 - distance), and how much of it is fill rather than outline, both in 16 levels (a 2x2
    supersample has 5); units are then pixels."""
    for i in range(CHUNK * lanes):
        strip = _work_item(i, lanes)
        while strip < strip_first.shape[0]:
            row_lo = strip * strip_rows
            row_hi = ti.min(strip * strip_rows + strip_rows, height) - 1
            if ti.static(analytic):
                _draw_strip_aa(center, radius, owner, strip_first[strip], strip_last[strip], row_lo, row_hi,
                               edge_band, width, key)
            else:
                _draw_strip(center, radius, owner, strip_first[strip], strip_last[strip], row_lo, row_hi,
                            edge_band, width, key)
            strip += CHUNK * lanes


@ti.func
def _draw_strip(center: ti.template(), radius: ti.template(), owner: ti.template(), first: ti.i32,
                last: ti.i32, row_lo: ti.i32, row_hi: ti.i32, edge_band: ti.f32, width: ti.i32,
                sample_key: ti.template()):
    for p in range(first, last):
        cx = center[p, 0]
        cy = center[p, 1]
        r = radius[p]
        r_inner = ti.max(r - edge_band, F32(0.0))
        y0 = ti.max(ti.cast(ti.floor(cy - r), ti.i32), row_lo)
        y1 = ti.min(ti.cast(ti.ceil(cy + r), ti.i32), row_hi)
        base = 2 * (owner[p] + 1)
        for y in range(y0, y1 + 1):
            dy = ti.cast(y, ti.f32) + F32(0.5) - cy
            if r * r - dy * dy >= F32(0.0):
                # the samples inside the disk; interior ones lie within the inner chord, the rest is outline
                x0, x1 = _chord(cx, r * r - dy * dy, 0, width - 1)
                i0, i1 = _chord(cx, r_inner * r_inner - dy * dy, x0, x1)
                row = y * width
                for x in range(x0, x1 + 1):
                    key = base
                    if x >= i0 and x <= i1:
                        key = base + 1
                    sample_key[row + x] = ti.max(sample_key[row + x], key)


@ti.func
def _chord(cx: ti.f32, half2: ti.f32, lo: ti.i32, hi: ti.i32):
    """Columns x in [lo, hi] whose centre x + 1/2 lies within the half chord sqrt(half2) of cx (on one row);
    half2 < 0: none (the empty span hi + 1 .. hi)."""
    x0 = hi + 1
    x1 = hi
    if half2 >= F32(0.0):
        half = ti.sqrt(half2)
        x0 = ti.max(ti.cast(ti.ceil(cx - half - F32(0.5)), ti.i32), lo)
        x1 = ti.min(ti.cast(ti.floor(cx + half - F32(0.5)), ti.i32), hi)
    return x0, x1


@ti.func
def _draw_strip_aa(center: ti.template(), radius: ti.template(), owner: ti.template(), first: ti.i32,
                   last: ti.i32, row_lo: ti.i32, row_hi: ti.i32, edge_band: ti.f32, width: ti.i32,
                   pixel_key: ti.template()):
    for p in range(first, last):
        cx = center[p, 0]
        cy = center[p, 1]
        r = radius[p]
        reach = r + F32(0.5)  # pixels whose centre is nearer than this are (partly) covered
        inner = r - edge_band  # inner edge of the outline band
        solid = inner - F32(0.5)  # pixels nearer than this are all fill, fully covered
        y0 = ti.max(ti.cast(ti.floor(cy - reach), ti.i32), row_lo)
        y1 = ti.min(ti.cast(ti.ceil(cy + reach), ti.i32), row_hi)
        base = (owner[p] + 1) << 8
        full = AA_INSIDE | base | 0xFF
        for y in range(y0, y1 + 1):
            dy = ti.cast(y, ti.f32) + F32(0.5) - cy
            if reach * reach - dy * dy > F32(0.0):
                x0, x1 = _chord(cx, reach * reach - dy * dy, 0, width - 1)
                # the solid span [s0, s1] takes ``full``; only the rims on either side need a distance
                s0, s1 = _chord(cx, ti.select(solid > F32(0.0), solid * solid - dy * dy, F32(-1.0)), x0, x1)
                row = y * width
                for x in range(x0, s0):
                    _rim_pixel(pixel_key, row + x, ti.cast(x, ti.f32) + F32(0.5) - cx, dy, r, reach, inner, base)
                for x in range(s0, s1 + 1):
                    pixel_key[row + x] = ti.max(pixel_key[row + x], full)
                for x in range(ti.max(s1 + 1, s0), x1 + 1):
                    _rim_pixel(pixel_key, row + x, ti.cast(x, ti.f32) + F32(0.5) - cx, dy, r, reach, inner, base)


@ti.func
def _rim_pixel(pixel_key: ti.template(), at: ti.i32, dx: ti.f32, dy: ti.f32, r: ti.f32, reach: ti.f32,
               inner: ti.f32, base: ti.i32):
    """A pixel on a disk's rim: coverage and fill in 16 levels from the distance of its centre (branch-free)."""
    distance = ti.sqrt(dx * dx + dy * dy)
    cover = ti.cast(ti.min(ti.max(reach - distance, F32(0.0)), F32(1.0)) * F32(15.0) + F32(0.5), ti.i32)
    fill = ti.cast(ti.min(ti.max(inner + F32(0.5) - distance, F32(0.0)), F32(1.0)) * F32(15.0) + F32(0.5), ti.i32)
    key = base | (fill << 4) | cover | ti.select(distance <= r, AA_INSIDE, 0)
    pixel_key[at] = ti.max(pixel_key[at], ti.select(cover > 0, key, 0))
