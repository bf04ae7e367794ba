/* finhil controller plugin ABI, version 1 (docs/controller-plugins.md).
 *
 * A controller plugin is a shared library that exports ONE symbol, FINHIL_PLUGIN_ENTRY_SYMBOL:
 *
 *     const finhil_plugin_table* finhil_controller_plugin_v1(void);
 *
 * returning a pointer to a static table (abi_version, name, function pointers). Everything crossing the
 * boundary is plain C: fixed-size structs of doubles and integers, C strings only at setup. A plugin may be
 * written in C, C++ or anything that can export a C symbol, with its own compiler and flags; no C++ type,
 * exception or allocation crosses the boundary.
 *
 * Lifecycle (one handle per run; finhil-controller calls these from one thread):
 *   create   setup, once per run: parameters, control period, plant summary, reference definition. May
 *            allocate, may fail (returns nonzero and writes a message into `error`). Not real-time.
 *   reset    before the first cycle and when the bench re-enables the amplifier: state to rest at theta_m0.
 *            Real-time: no allocation, no blocking.
 *   update   every control period. REAL-TIME: no allocation (no malloc/new, no std::vector growth, no
 *            std::string), no locks, no system calls, no I/O, no logging, no exceptions escaping, bounded
 *            time. Returns a result code; it never blocks and never throws.
 *   certificate  (optional, may be NULL) after create: the guarantee the controller's owner declares. The
 *            bench scores the run against it as against a derived certificate and marks it
 *            "declared, not derived".
 *   destroy  teardown, once. May free.
 *
 * Units: SI, motor side (theta_m = theta_L / (K1 K2)); command in volts at the amplifier input.
 * Compatibility: a loader rejects a table whose abi_version differs from FINHIL_PLUGIN_ABI_VERSION. Any
 * change of a struct below changes the version.
 */
#ifndef FINHIL_CONTROLLER_PLUGIN_ABI_H
#define FINHIL_CONTROLLER_PLUGIN_ABI_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define FINHIL_PLUGIN_ABI_VERSION 1u
/** The one exported symbol (a function returning the table). */
#define FINHIL_PLUGIN_ENTRY_SYMBOL "finhil_controller_plugin_v1"
#define FINHIL_PLUGIN_ERROR_SIZE 512u
#define FINHIL_PLUGIN_NOTE_SIZE 256u

#if defined(_WIN32)
#define FINHIL_PLUGIN_EXPORT __declspec(dllexport)
#else
#define FINHIL_PLUGIN_EXPORT __attribute__((visibility("default")))
#endif

/* ---- setup inputs -------------------------------------------------------------------------------------- */

/** One parameter of the plan's controller block (`params:` of the scenario), as text. `library` is the
 *  plugin's own path; every other key is the plugin's. Valid only during create(). */
typedef struct finhil_param {
  const char* key;
  const char* value;
} finhil_param;

/** Nominal plant as the design model sees it (the plant card's nominal values; the bench's overrides
 *  are the plant's secret). Motor model (eq. 16-17): theta_m'' = a1 theta_m' + b1 u_c + c1 T_L. */
typedef struct finhil_plant_summary {
  double I_eq;             /**< equivalent inertia at the motor [kg m^2] */
  double a1;               /**< [1/s] (< 0) */
  double b1;               /**< [rad/s^2/V] (> 0) */
  double c1;               /**< [rad/s^2/(N m)] */
  double gear;             /**< K1 K2 = theta_L / theta_m */
  double u_c_max;          /**< command saturation [V]; the bench clips to +-u_c_max regardless */
  double pot_lsb_motor_rad;    /**< one potentiometer count on the motor side [rad] */
  double tach_lsb_radps;       /**< one tachometer count [rad/s] (0: no tachometer on the card) */
  uint8_t has_tachometer;      /**< 1: the card has a tachometer channel */
  uint8_t reserved[7];
  /** The full plant card as YAML (the syntax of the files in config/plant), NUL-terminated, or NULL. Valid only during
   *  create(). Lets a plugin build its own model (the built-in plugin parses it). */
  const char* plant_card_yaml;
} finhil_plant_summary;

/** Reference kinds of the plan (docs/scenarios.md); mirrors finhil::controller::Reference. */
enum finhil_reference_kind {
  FINHIL_REF_CONSTANT = 0,
  FINHIL_REF_SINE = 1,
  FINHIL_REF_STEP = 2,
  FINHIL_REF_CHIRP = 3,
  FINHIL_REF_SQUARE = 4,
  FINHIL_REF_TRAPEZOID = 5,
  FINHIL_REF_TABLE = 6
};

/** The plan's reference definition (for design ranges; the per-cycle samples come in update()). */
typedef struct finhil_reference_def {
  int32_t kind;            /**< finhil_reference_kind */
  int32_t axis_fin;        /**< 1: values are fin angles, 0: motor angles */
  double amplitude_rad, offset_rad, frequency_hz, frequency_end_hz, phase_rad;
  double t_start_s, ramp_s, hold_s, sweep_s;
  const double* table_t_s;       /**< kind table: n_table knots (valid only during create) */
  const double* table_value_rad;
  size_t n_table;
} finhil_reference_def;

typedef struct finhil_plugin_create_args {
  uint32_t abi_version;          /**< FINHIL_PLUGIN_ABI_VERSION of the loader */
  uint32_t reserved;
  double control_period_s;       /**< update() is called every control_period_s (lockstep: every tick) */
  const finhil_param* params;    /**< n_params entries, sorted by key (library= included) */
  size_t n_params;
  const finhil_plant_summary* plant;       /**< never NULL */
  const finhil_reference_def* reference;   /**< NULL when the caller has none */
} finhil_plugin_create_args;

/** What create() reports about the controller it built. */
typedef struct finhil_plugin_info {
  uint8_t uses_tachometer;  /**< 1: update() reads omega_m (the bench then subscribes to the tachometer) */
  uint8_t reports_rho;      /**< 1: command.rho is a bounding-function value worth recording (else NaN is
                                 recorded) */
  uint8_t reserved[6];
} finhil_plugin_info;

/* ---- real-time data ------------------------------------------------------------------------------------ */

typedef struct finhil_measurement {
  double t_s;              /**< sample time [s] */
  double theta_m_rad;      /**< measured motor angle [rad] */
  double omega_m_radps;    /**< measured motor speed [rad/s] (tachometer) */
  uint8_t theta_m_valid;   /**< 0: no new/valid pot sample this cycle (hold or predict) */
  uint8_t omega_m_valid;   /**< 0: no tachometer reading this cycle */
  uint8_t reserved[6];
} finhil_measurement;

/** Motor-side reference at t: theta_m^d, its first and second derivative. */
typedef struct finhil_reference {
  double theta_m_rad;
  double omega_m_radps;
  double alpha_m_radps2;
} finhil_reference;

/** Result codes of update(). >= 0: the command is valid; < 0: it is not (the bench commands 0 V for this
 *  cycle and counts the error). */
enum finhil_plugin_result {
  FINHIL_PLUGIN_OK = 0,
  FINHIL_PLUGIN_SATURATED = 1,     /**< the command was clipped to +-u_c_max */
  FINHIL_PLUGIN_STALE_ANGLE = 2,   /**< theta_m_valid was 0: held / predicted */
  FINHIL_PLUGIN_NO_VELOCITY = 3,   /**< a tachometer controller had no omega_m: used its fallback */
  FINHIL_PLUGIN_ERROR = -1         /**< no valid command this cycle */
};

/** The command and the internals the bench records as telemetry (set what you have, 0 otherwise). */
typedef struct finhil_command {
  double u_c_V;            /**< amplifier input command [V]; clipped by the bench to +-u_c_max */
  double xhat1_rad;        /**< angle the law used (measured or estimated) */
  double xhat2_radps;      /**< speed the law used */
  double mu;               /**< internal: sliding variable / output */
  double p_V;              /**< internal: robust term [V] */
  double rho_V;            /**< internal: bounding function value [V] (recorded when info.reports_rho) */
  double u_unsat_V;        /**< command before clipping [V] */
} finhil_command;

/* ---- declared certificate ------------------------------------------------------------------------------ */

enum finhil_certificate_form {
  /** E = { x~' M x~ <= c }, x~ = [theta_m - theta_m^d, omega_m - omega_m^d] (motor-side tracking error). */
  FINHIL_CERT_ELLIPSOID = 1,
  /** |theta_L - theta_L^d| <= fin_bound_deg for t >= entry_time_s (scored as the ellipsoid
   *  M = diag(1/b^2, 1e-12/b^2), c = 1, b = fin_bound_deg / gear in rad: a bound on the angle error only). */
  FINHIL_CERT_FIN_BOUND = 2
};

/** The guarantee the owner declares, in the same form as design.json's certificate. A negative number
 *  means "not stated" for every field documented so. */
typedef struct finhil_certificate {
  int32_t form;                  /**< finhil_certificate_form */
  int32_t reserved0;
  double M[2][2];                /**< ELLIPSOID: symmetric positive definite */
  double c;                      /**< ELLIPSOID: level (> 0) */
  double fin_bound_deg;          /**< FIN_BOUND: bound on the fin-angle error [deg] (> 0) */
  double entry_time_s;           /**< the error is inside the set for every t >= entry_time_s (< 0: none) */
  /* assumptions the claim is made under (checked on the run's records) */
  double T_s;                    /**< control period the claim holds for (< 0: not stated) */
  double rho_max_V;              /**< bound on the lumped uncertainty |e| [V] (< 0: not stated) */
  double delta_rho_V;            /**< allowance |e| <= rho + delta_rho (< 0: 0) */
  double quant_theta_m_rad, quant_omega_m_radps;   /**< measurement quantisation (< 0: not stated) */
  double noise_theta_m_rad, noise_omega_m_radps;   /**< measurement noise beyond it (< 0: not stated) */
  double u_c_max_V;              /**< (< 0: the plant's) */
  uint8_t saturation_free;       /**< 1: the claim assumes the command never saturates */
  uint8_t no_can_loss;           /**< 1: the claim assumes no CAN loss / E2E error */
  uint8_t no_stale_samples;      /**< 1: the claim assumes a fresh sample in every cycle */
  uint8_t has_box;               /**< 1: box_* below state the parameter box the claim covers */
  uint8_t reserved1[4];
  double box_d_min[5], box_d_max[5];   /**< the plant card's uncertainty box d1..d5 */
  double box_U_min, box_U_max;
  char note[FINHIL_PLUGIN_NOTE_SIZE];  /**< NUL-terminated free text (how the claim was obtained) */
} finhil_certificate;

/* ---- the table ----------------------------------------------------------------------------------------- */

typedef struct finhil_plugin_table {
  uint32_t abi_version;          /**< FINHIL_PLUGIN_ABI_VERSION the plugin was built with */
  uint32_t reserved;
  const char* name;              /**< short controller name (design.json "plugin.name") */
  /** Build a controller. Returns 0 and sets *handle and *info, or nonzero and writes a NUL-terminated
   *  message (naming the parameter and value) into error[error_size]. */
  int (*create)(const finhil_plugin_create_args* args, void** handle, finhil_plugin_info* info, char* error,
                size_t error_size);
  /** REAL-TIME. One control cycle. */
  int (*update)(void* handle, const finhil_measurement* measurement, const finhil_reference* reference,
                finhil_command* command);
  /** REAL-TIME. State to rest at (theta_m0, omega_m0). */
  void (*reset)(void* handle, double theta_m0_rad, double omega_m0_radps);
  void (*destroy)(void* handle);
  /** Optional (NULL: no certificate). Returns 1 and fills *out when a certificate is declared, 0 when not. */
  int (*certificate)(void* handle, finhil_certificate* out);
} finhil_plugin_table;

/** Signature of the entry symbol. */
typedef const finhil_plugin_table* (*finhil_plugin_entry_fn)(void);

#ifdef __cplusplus
}
#endif

#endif /* FINHIL_CONTROLLER_PLUGIN_ABI_H */
