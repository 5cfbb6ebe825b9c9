#!/usr/bin/env bash
# The GPU run: the settled-bed bench with Taichi CUDA for 1M disks, one prepared script.
#
#   bash bench/device_run.sh            # on a machine with an NVIDIA GPU (run from the repository root)
#
# No LAMMPS there: the bed is a generated touching hex lattice (bench_box2d --synthetic) that first sits
# down under gravity for 2000 steps, then 3 x 2000 timed steps. Prints particle-steps/s and writes
# bench/results/gpu_1m.{md,json} (and copies them to $OUT when that is set). Goal: >= 1e8 on one H100.
set -euo pipefail
export TI_SKIP_VERSION_CHECK=ON
cd "$(dirname "$0")/.."
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv || true
python - <<'PY'
import taichi as ti
ti.init(arch=ti.cuda)
print("taichi cuda ok:", ti.lang.impl.current_cfg().arch)
PY
timeout 480 python -m bench.bench_box2d --arch cuda --precision f64 --no-lammps --synthetic 1000000 \
    --steps 2000 --repeats 3 --name gpu_1m
# f32 for comparison (same scene; positions near 1e1 m keep ~1e-6 m resolution, check before relying on it)
timeout 300 python -m bench.bench_box2d --arch cuda --precision f32 --no-lammps --synthetic 1000000 \
    --steps 2000 --repeats 3 --name gpu_1m_f32 || echo "f32 run failed (see above)"
if [ -n "${OUT:-}" ]; then cp bench/results/gpu_1m*.md bench/results/gpu_1m*.json "$OUT"/ 2>/dev/null || true; fi
