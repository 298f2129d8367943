# sourced by each call: card, date, commit; a filter for log noise
T=${BUDGET:-560}; left() { echo $((T - SECONDS)); }
{ nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader; date -u; echo "code $(cat .device/commit.txt)"; echo "XLA_FLAGS=${XLA_FLAGS:-}"; python3 -c "import jax; print('jax', jax.__version__)"; } > $OUT/card.txt 2>&1
cat $OUT/card.txt
export PYTHONUNBUFFERED=1
F='warn|^\s*$|E0000|W0000|cuda_dnn|cuda_fft|cuda_blas|absl'
