/* The exported policy fed a recorded evaluation, on the STM32F405 under QEMU (-DSPIKESERVO_MCU)
 * and, as the same file, on the host: each prints one line per control step,
 *
 *   <step> <spikes> <vx> <vy> <vz>      (the commands as the hex of their 32-bit patterns)
 *
 * and the two outputs must be identical (snn_mcu_test). Lines starting with '#' are the
 * emulated build's measurements: SysTick ticks per step for the policy and for a dense ANN of the
 * same sizes, of the projection and of the projection with fc2, and a calibration of ticks per
 * instruction (docs/onboard.md).
 *
 * The module's .c is included, so this is one translation unit: the dense-ANN baseline uses the
 * very weight arrays and projection of the module. newlib's printf has no %a, hence the hex.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "spikeservo_policy.c"

/* static const float onboard_obs[ONBOARD_OBS_STEPS][6]: the recorded evaluation's observations. */
#include "onboard_obs.inc"

/* Then observations no camera sends, so that both builds also run the clamp: non-finite and out
 * of range components, a negative zero, a subnormal. */
static const float extra_obs[][6] = {
    {NAN, 2.0f, -3.0f, INFINITY, -INFINITY, 0.5f},
    {1.5f, -1.5f, 1e30f, -0.0f, -1e-40f, 7.0f},
    {0.5f, 0.1f, -0.1f, 0.3f, 0.0f, 0.0f},
};
#define EXTRA_STEPS ((int)(sizeof extra_obs / sizeof extra_obs[0]))

#define P(name) spikeservo_policy_##name
#define P_NEURONS SPIKESERVO_POLICY_NEURONS
#define P_HIDDEN SPIKESERVO_POLICY_PROJ_HIDDEN

#ifdef SPIKESERVO_MCU
/* SysTick (ARMv7-M system control space), counting down from RVR at the processor clock. */
#define SYST_CSR (*(volatile uint32_t*)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t*)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t*)0xE000E018u)
extern void initialise_monitor_handles(void);
static uint32_t ticks_now(void) { return SYST_CVR; }
static uint32_t ticks_since(uint32_t start) { return (start - SYST_CVR) & 0xFFFFFFu; }
#else
static uint32_t ticks_now(void) { return 0; }
static uint32_t ticks_since(uint32_t start) { return start; }
#endif

static uint32_t bits_of(float f) {
  uint32_t u;
  memcpy(&u, &f, sizeof u);
  return u;
}

/* The dense ANN of the same sizes: the module's projection and fc2 kernel, then ReLU in place of
 * the T LIF steps, and a dense readout over every neuron. Its weights are the policy's (only the
 * cost is compared; its commands mean nothing). */
static void dense_ann_step(const float obs[6], float cmd[3]) {
  float h[P_HIDDEN];
  float a[P_NEURONS];
  int n, j;
  P(project)(obs, h);
  for (n = 0; n < P_NEURONS; n += 4) {
    const int block = P(fc2_block)(h, n, a + n);
    for (j = 0; j < block; ++j) a[n + j] = a[n + j] > 0.0f ? a[n + j] : 0.0f;
  }
  for (j = 0; j < 3; ++j) {
    float u = P(readout_bias)[j];
    for (n = 0; n < P_NEURONS; ++n) u += P(readout_weight)[n][j] * a[n];
    cmd[j] = P(v_max)[j] * P(tanhf)(u);
  }
}

#ifdef SPIKESERVO_MCU
__attribute__((noinline)) static void nop_block(void) { __asm volatile(".rept 1000\n\tnop\n\t.endr"); }
#endif

static P(state) policy_state; /* static: in .bss, as firmware would hold it */

int main(void) {
  const int steps = ONBOARD_OBS_STEPS + EXTRA_STEPS;
  int t;
#ifdef SPIKESERVO_MCU
  initialise_monitor_handles();
  SYST_RVR = 0xFFFFFFu;
  SYST_CVR = 0;
  SYST_CSR = 5u; /* enabled, processor clock, no interrupt */
#endif
  P(reset)(&policy_state);
  for (t = 0; t < steps; ++t) {
    const float* obs = t < ONBOARD_OBS_STEPS ? onboard_obs[t] : extra_obs[t - ONBOARD_OBS_STEPS];
    float cmd[3];
    const uint32_t start = ticks_now();
    const uint32_t spikes = P(step)(&policy_state, obs, cmd);
    const uint32_t ticks = ticks_since(start);
    printf("%d %lu %08lx %08lx %08lx\n", t, (unsigned long)spikes, (unsigned long)bits_of(cmd[0]),
           (unsigned long)bits_of(cmd[1]), (unsigned long)bits_of(cmd[2]));
#ifdef SPIKESERVO_MCU
    printf("#snn_ticks %d %lu %lu\n", t, (unsigned long)spikes, (unsigned long)ticks);
#else
    (void)ticks;
#endif
  }
#ifdef SPIKESERVO_MCU
  for (t = 0; t < ONBOARD_OBS_STEPS; ++t) {
    float cmd[3];
    const uint32_t start = ticks_now();
    dense_ann_step(onboard_obs[t], cmd);
    printf("#ann_ticks %d %lu\n", t, (unsigned long)ticks_since(start));
  }
  for (t = 0; t < ONBOARD_OBS_STEPS; ++t) {
    /* Where a step goes: the projection alone, then the projection and fc2. */
    float h[P_HIDDEN], x[P_NEURONS];
    int n;
    uint32_t start = ticks_now(), project;
    P(project)(onboard_obs[t], h);
    project = ticks_since(start);
    start = ticks_now();
    P(project)(onboard_obs[t], h);
    for (n = 0; n < P_NEURONS; n += 4) (void)P(fc2_block)(h, n, x + n);
    printf("#part_ticks %d project %lu project_fc2 %lu\n", t, (unsigned long)project, (unsigned long)ticks_since(start));
  }
  {
    /* Ticks per instruction: ten calls of 1,000 NOPs (10 x 1,002 instructions with the bl and
     * the bx lr) against an empty interval (the two SysTick reads themselves). */
    uint32_t start = ticks_now();
    const uint32_t empty = ticks_since(start);
    start = ticks_now();
    for (t = 0; t < 10; ++t) nop_block();
    printf("#calibration instructions %d ticks %lu empty %lu\n", 10 * 1002 + 10 * 3, (unsigned long)ticks_since(start),
           (unsigned long)empty);
  }
#else
  (void)dense_ann_step;
#endif
  return 0;
}
