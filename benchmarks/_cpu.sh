# Sourced by the benchmark scripts: the CPU kind every figure names, and the CPU's model name.
#   cpu_kind:  avx512_bf16 (oneDNN bf16 kernels: `avx512_bf16` in /proc/cpuinfo) or no_avx512_bf16
#   cpu_model: the "model name" line of /proc/cpuinfo
# Compare timings only within one kind (README, "The machine"); reports are named after cpu_kind.
cpu_kind=$(grep -q avx512_bf16 /proc/cpuinfo && echo "avx512_bf16" || echo "no_avx512_bf16")
cpu_model=$(grep -m1 "model name" /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//' || true)
