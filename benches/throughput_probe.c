/* The machine's speed right now, for reading a wall time taken on a shared virtual machine:
 * 4e8 dependent double-precision additions (x86-64 only; 4 cycles each on the cores of
 * benches/README.md), reported as the clock rate they imply. On the slower Intel VM of
 * benches/README.md it read 2.3 GHz in its fast phases and 1.8-2.1 GHz in its slow ones, minutes
 * apart, and the wall times of the same binary followed it ("The digital loop on the slower
 * Intel VM (fifth session)").
 *
 *   gcc -O2 benches/throughput_probe.c -o /tmp/throughput_probe && /tmp/throughput_probe
 */
#include <stdio.h>
#include <time.h>

int main(void) {
    const long n = 400000000;
    double x = 1.0;
    struct timespec a, b;
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (long i = 0; i < n; i++) {
        __asm__ volatile("addsd %1, %0" : "+x"(x) : "x"(1e-9));
    }
    clock_gettime(CLOCK_MONOTONIC, &b);
    double s = (double)(b.tv_sec - a.tv_sec) + 1e-9 * (double)(b.tv_nsec - a.tv_nsec);
    printf("%.3f s for %ld dependent additions: %.2f GHz at 4 cycles each\n", s, n, 4.0 * n / s / 1e9);
    return x < 0.0;
}
