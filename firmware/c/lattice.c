/* Hand-written C reference of the firmware's 8 x 8 lattice Forward Euler sub-step, for the
 * instruction-count comparison: the same physics as motes' (spring list of zero-rest-length
 * springs with stiffness k and relative damping b, forces from the state before the step,
 * x += dt v, v += dt / m f, pinned boundary with inverse mass 0), f32, array of structs.
 * Bare metal: vector table, reset handler, semihosting exit; no libc. */
#include <stdint.h>

#define SIDE 8
#define N (SIDE * SIDE)
#define M (2 * SIDE * (SIDE - 1))
#define STEPS 10

typedef struct { int a, b; } spring_t;

static float x[N][3], v[N][3], f[N][3], inv_m[N];
static spring_t springs[M];

__attribute__((noinline)) void bench_begin(void) { __asm volatile("nop"); }
__attribute__((noinline)) void bench_end(void) { __asm volatile("nop\n nop"); }

static void step(float k, float b, float dt) {
    for (int i = 0; i < N; i++) f[i][0] = f[i][1] = f[i][2] = 0.0f;
    for (int e = 0; e < M; e++) {
        int a = springs[e].a, c = springs[e].b;
        for (int d = 0; d < 3; d++) {
            float fd = -k * (x[a][d] - x[c][d]) - b * (v[a][d] - v[c][d]);
            f[a][d] += fd;
            f[c][d] -= fd;
        }
    }
    for (int i = 0; i < N; i++) {
        float h = dt * inv_m[i];
        for (int d = 0; d < 3; d++) {
            x[i][d] += dt * v[i][d];
            v[i][d] += h * f[i][d];
        }
    }
}

static void semihosting_exit(int ok) {
    /* SYS_EXIT_EXTENDED-free form: r0 = SYS_EXIT (0x18), r1 = ADP_Stopped_ApplicationExit */
    uint32_t reason = ok ? 0x20026 : 0x20024;
    __asm volatile("movs r0, #0x18\n mov r1, %0\n bkpt 0xab" : : "r"(reason) : "r0", "r1", "memory");
    for (;;) {}
}

extern uint32_t __bss_start, __bss_end;

void reset(void) {
#if defined(__ARM_FP)
    *(volatile uint32_t *)0xE000ED88 |= 0xFu << 20; /* CPACR: enable the FPU (CP10, CP11) */
    __asm volatile("dsb\n isb");
#endif
    for (uint32_t *p = &__bss_start; p < &__bss_end; p++) *p = 0;
    int n = 0;
    for (int i = 0; i < SIDE; i++) {
        for (int j = 0; j < SIDE; j++) {
            int id = i * SIDE + j;
            if (i + 1 < SIDE) { springs[n].a = id; springs[n].b = id + SIDE; n++; }
            if (j + 1 < SIDE) { springs[n].a = id; springs[n].b = id + 1; n++; }
            int lifted = i >= 3 && i <= 4 && j >= 3 && j <= 4;
            x[id][0] = i / 8.0f; x[id][1] = j / 8.0f; x[id][2] = lifted ? 0.25f : 0.0f;
            int boundary = i == 0 || j == 0 || i == SIDE - 1 || j == SIDE - 1;
            inv_m[id] = boundary ? 0.0f : 1.0f;
        }
    }
    bench_begin();
    for (int s = 0; s < STEPS; s++) step(1.0f, 0.2f, 0.01f);
    bench_end();
    semihosting_exit(x[27][2] == x[27][2]);
}

extern uint32_t __stack_top;
__attribute__((section(".vectors"), used)) const void *vectors[2] = { &__stack_top, (void *)reset };
