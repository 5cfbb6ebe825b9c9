"""The runtime keeps Taichi's offline kernel cache large enough that runs of several designs do not evict each
other's kernels (Taichi's own limit, 100 MiB, is passed by a few engine configurations)."""
from kernels.runtime import OFFLINE_CACHE_BYTES, ensure_init


def test_offline_cache_limit_is_raised_above_taichis_default():
    ensure_init()
    from taichi.lang import impl

    cfg = impl.current_cfg()
    assert cfg.offline_cache
    assert cfg.offline_cache_max_size_of_files == OFFLINE_CACHE_BYTES >= 1 << 30
