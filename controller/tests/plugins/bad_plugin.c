/* Test plugins in plain C (test_plugin.cpp): one source, one variant per target (BAD_VARIANT):
 *   1 not_a_plugin    a shared library without the entry symbol
 *   2 abi_mismatch    a table that says ABI version FINHIL_PLUGIN_ABI_VERSION + 1
 *   3 missing_update  a table without the update function
 *   4 create_fails    create() returns an error naming the parameter
 *   5 c_zero          a valid plugin in C: commands 0 V (1e9 V on a stale angle: clipped by the loader)
 *   6 c_error         a valid plugin in C whose update() fails on a stale angle (returns FINHIL_PLUGIN_ERROR)
 */
#include <stdio.h>
#include <string.h>

#include "finhil/controller/plugin_abi.h"

#if BAD_VARIANT == 1
FINHIL_PLUGIN_EXPORT int finhil_something_else(void) { return 42; }
#else
static int g_instance __attribute__((unused));
static int create(const finhil_plugin_create_args* a, void** handle, finhil_plugin_info* info, char* error,
                  size_t error_size) {
  (void)a;
#if BAD_VARIANT == 4
  (void)handle;
  (void)info;
  const char* gain = "(none)";
  for (size_t i = 0; i < a->n_params; ++i)
    if (strcmp(a->params[i].key, "gain") == 0) gain = a->params[i].value;
  snprintf(error, error_size, "parameter 'gain': value '%s' must be > 0", gain);
  return 1;
#else
  (void)error;
  (void)error_size;
  *handle = &g_instance;
  info->uses_tachometer = 0;
  info->reports_rho = 0;
  return 0;
#endif
}
__attribute__((unused)) static int update(void* handle, const finhil_measurement* m, const finhil_reference* r, finhil_command* c) {
  (void)handle;
  (void)m;
  (void)r;
  memset(c, 0, sizeof *c);
  c->u_c_V = m->theta_m_valid ? 0.0 : 1e9; /* clipped by the loader */
#if BAD_VARIANT == 6
  if (!m->theta_m_valid) return FINHIL_PLUGIN_ERROR;
#endif
  return FINHIL_PLUGIN_OK;
}
static void reset(void* handle, double t0, double w0) {
  (void)handle;
  (void)t0;
  (void)w0;
}
static void destroy(void* handle) { (void)handle; }

static const finhil_plugin_table kTable = {
#if BAD_VARIANT == 2
    FINHIL_PLUGIN_ABI_VERSION + 1u,
#else
    FINHIL_PLUGIN_ABI_VERSION,
#endif
    0u, "bad_plugin", create,
#if BAD_VARIANT == 3
    NULL,
#else
    update,
#endif
    reset, destroy, NULL};

FINHIL_PLUGIN_EXPORT const finhil_plugin_table* finhil_controller_plugin_v1(void) { return &kTable; }
#endif
