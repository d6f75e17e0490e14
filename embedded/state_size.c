/*
 * sizeof the runtime's structs, read off the object file without running it:
 * each size is the length of a char array (arm-none-eabi-nm -S prints it); and the offset of the state's
 * kernel table pointer, by which report.py tells which kernel an indirect call of the runtime makes.
 */
#include <stddef.h>

#include "sepahrs.h"

char sepahrs_sizeof_state[sizeof(sepahrs_state)];
char sepahrs_sizeof_params[sizeof(sepahrs_params)];
char sepahrs_sizeof_motion[sizeof(sepahrs_motion)];
char sepahrs_sizeof_memory[sizeof(sepahrs_memory)];
char sepahrs_offsetof_state_kernels[offsetof(sepahrs_state, kernels)];
