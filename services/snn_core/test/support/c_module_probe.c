/* See c_module_probe.h. */
#include "c_module_probe.h"

#include "probe.c"

float probe_module_expf(float x) { return probe_expf(x); }
float probe_module_tanhf(float x) { return probe_tanhf(x); }
const float* probe_module_fc1_weight(void) { return &probe_fc1_weight[0][0]; }
const float* probe_module_fc2_weight(void) { return &probe_fc2_weight[0][0]; }
const float* probe_module_readout_weight(void) { return &probe_readout_weight[0][0]; }
const float* probe_module_ln_weight(void) { return probe_ln_weight; }
