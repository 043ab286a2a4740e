# The memory floor's bandwidth: a 512 MiB memcpy (Python's bytearray slice copy is one memcpy),
# read + write counted; run with nothing else on the machine (measure.sh memcpy).
import time
n = 512 * 1024 * 1024
a = bytearray(n); b = bytearray(n)
for i in range(0, n, 4096): a[i] = 1
b[:] = a
best = []
for k in range(8):
    t = time.perf_counter(); b[:] = a; dt = time.perf_counter() - t
    best.append(dt)
best.sort()
med = best[len(best)//2]
print(f"memcpy of 512 MiB: median {med*1e3:.1f} ms, best {best[0]*1e3:.1f} ms over 8 copies; read + write {2*n/med/1e9:.1f} GB/s (median), {2*n/best[0]/1e9:.1f} GB/s (best)")
