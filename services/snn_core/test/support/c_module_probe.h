/* The static internals of an exported C module (prefix `probe`, the trained weights), reached by
 * including its .c in c_module_probe.c: its own exp and tanh, and its weight arrays as compiled. */
#ifndef SPIKESERVO_C_MODULE_PROBE_H
#define SPIKESERVO_C_MODULE_PROBE_H

#ifdef __cplusplus
extern "C" {
#endif

float probe_module_expf(float x);
float probe_module_tanhf(float x);
/* Row-major, as the module stores them: fc1 [hidden][6], fc2 [neurons][hidden], readout [neurons][3]. */
const float* probe_module_fc1_weight(void);
const float* probe_module_fc2_weight(void);
const float* probe_module_readout_weight(void);
const float* probe_module_ln_weight(void);

#ifdef __cplusplus
}
#endif

#endif
