/* finhil_cyclone_sub — a Cyclone DDS (another vendor) C subscriber for finhil's Plan and TelemetryBatch.
 * The types come from the very same finhil.idl compiled with Cyclone's `idlc -l c`. It checks every field
 * against the values the Fast DDS side writes (idl/tests/samples.hpp).
 *   finhil_cyclone_sub RUN_ID N_BATCHES TIMEOUT_MS [READY_FILE]
 *     exit 0: plan + N batches received and correct; 1: not. READY_FILE is created once the telemetry reader
 *     has matched a writer (the Fast DDS publisher waits for it: data written to a volatile topic before the
 *     reader side completed matching is legitimately not delivered).
 * Domain: env FINHIL_DDS_DOMAIN (default 42); partition: env FINHIL_DDS_PARTITION (default "finhil");
 * network: CYCLONEDDS_URI (the CTest script restricts Cyclone to lo). */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <dds/dds.h>

#include "finhil.h"

static int errors = 0;
#define CHECK(cond)                                                   \
  do {                                                                \
    if (!(cond)) {                                                    \
      fprintf(stderr, "cyclone_sub: mismatch: %s (line %d)\n", #cond, __LINE__); \
      ++errors;                                                       \
    }                                                                 \
  } while (0)

static int check_plan(const finhil_msg_Plan *p, const char *run_id) {
  const int before = errors;
  CHECK(strcmp(p->run_id, run_id) == 0);
  CHECK(strcmp(p->suite, "dds-test") == 0);
  CHECK(strcmp(p->scenario, "paper_sine") == 0);
  CHECK(p->seed == 0x0123456789ABCDEFULL);
  CHECK(p->time_mode == finhil_msg_TIME_LOCKSTEP);
  CHECK(p->duration_s == 2.5 && p->settle_time_s == 0.5 && p->control_period_s == 1e-3);
  CHECK(p->start_delay_s == 0.25);
  CHECK(strlen(p->plant_card_yaml) == 3000);
  for (size_t i = 0; i < 3000 && p->plant_card_yaml[i] != '\0'; ++i) {
    if (p->plant_card_yaml[i] != (char)('a' + (int)(i % 26))) { CHECK(0 && "plant_card_yaml content"); break; }
  }
  CHECK(p->plant_overrides._length == 1);
  if (p->plant_overrides._length == 1) {
    CHECK(strcmp(p->plant_overrides._buffer[0].key, "J_m") == 0);
    CHECK(strcmp(p->plant_overrides._buffer[0].value, "1.5e-5") == 0);
  }
  CHECK(strcmp(p->controller.name, "robust_observer") == 0);
  CHECK(p->controller.params._length == 3);
  for (uint32_t i = 0; i < p->controller.params._length && i < 3; ++i) {
    char k[16], v[16];
    snprintf(k, sizeof k, "k%u", i);
    snprintf(v, sizeof v, "%u", i * 10);
    CHECK(strcmp(p->controller.params._buffer[i].key, k) == 0);
    CHECK(strcmp(p->controller.params._buffer[i].value, v) == 0);
  }
  const finhil_msg_ReferenceDef *r = &p->reference;
  CHECK(r->kind == finhil_msg_REF_TABLE && r->axis == finhil_msg_AXIS_MOTOR);
  CHECK(r->amplitude_rad == 0.125 && r->offset_rad == -0.0625 && r->frequency_hz == 0.5);
  CHECK(r->frequency_end_hz == 4.0 && r->phase_rad == 0.75 && r->t_start_s == 0.1);
  CHECK(r->ramp_s == 0.2 && r->hold_s == 0.3 && r->sweep_s == 1.5);
  CHECK(r->table_t_s._length == 50 && r->table_value_rad._length == 50);
  for (int i = 0; i < 50 && r->table_t_s._length == 50 && r->table_value_rad._length == 50; ++i) {
    CHECK(r->table_t_s._buffer[i] == 0.01 * i);
    CHECK(r->table_value_rad._buffer[i] == 0.001 * i * i);
  }
  CHECK(p->load._length == 2);
  for (uint32_t s = 0; s < p->load._length && s < 2; ++s) {
    const finhil_msg_LoadSegment *seg = &p->load._buffer[s];
    CHECK(seg->t_start_s == 1.0 * s);
    CHECK(seg->model == (s == 0 ? finhil_msg_LOAD_EQ14 : finhil_msg_LOAD_EQ15));
    for (size_t k = 0; k < 5; ++k) CHECK(seg->d[k] == 0.1 * (double)(k + 1) + (double)s);
    CHECK(seg->extra_torque_nm == 0.05 * s);
  }
  CHECK(p->flow._length == 1);
  if (p->flow._length == 1) {
    CHECK(p->flow._buffer[0].t_start_s == 0.0 && p->flow._buffer[0].u_mps == 1.5 && p->flow._buffer[0].ramp_s == 0.5);
  }
  CHECK(p->sensor_faults._length == 1);
  if (p->sensor_faults._length == 1) {
    const finhil_msg_SensorFault *sf = &p->sensor_faults._buffer[0];
    CHECK(sf->kind == finhil_msg_SF_TACH_STUCK && sf->t_start_s == 1.0 && sf->t_end_s == -1.0 && sf->value == 3.25);
  }
  CHECK(p->can_faults._length == 1);
  if (p->can_faults._length == 1) {
    const finhil_msg_CanFault *cf = &p->can_faults._buffer[0];
    CHECK(cf->kind == finhil_msg_CF_DELAY && cf->can_id == 0xFFFFFFFFu && cf->node_id == 7);
    CHECK(cf->probability == 0.125 && cf->delay_s == 2e-3 && cf->jitter_s == 5e-4);
    CHECK(cf->t_start_s == 0.5 && cf->t_end_s == 1.5);
  }
  CHECK(strcmp(p->can_uri, "udp://239.255.70.1:47001") == 0);
  CHECK(p->watchdog_s == 0.02);
  return errors == before;
}

static int check_batch(const finhil_msg_TelemetryBatch *b, const char *run_id) {
  const int before = errors;
  CHECK(strcmp(b->run_id, run_id) == 0);
  CHECK(b->samples._length == 200);
  for (uint32_t j = 0; j < b->samples._length && j < 200; ++j) {
    const finhil_msg_TelemetrySample *s = &b->samples._buffer[j];
    const double x = (double)(b->batch_index * 200u + j);
    CHECK(s->t_s == x * 1e-3 && s->u_c == 0.25 * x - 1.0);
    CHECK(s->y_theta_m == x / 3.0 && s->y_omega_m == -x / 7.0);
    CHECK(s->xd1 == x * 0.5 && s->xd2 == x * 0.25 && s->xd2_dot == x * 0.125);
    CHECK(s->xhat1 == x + 0.5 && s->xhat2 == x - 0.5);
    CHECK(s->mu == 1.0 / (x + 1.0) && s->p == 2.0 * x && s->rho == 3.0 * x);
    CHECK(s->compute_ns == 1000u + j && s->flags == j % 8u);
    if (errors != before) break;
  }
  return errors == before;
}

static dds_entity_t make_sub(dds_entity_t pp, const char *part) {
  dds_qos_t *q = dds_create_qos();
  dds_qset_partition1(q, part);
  const dds_entity_t sub = dds_create_subscriber(pp, q, NULL);
  dds_delete_qos(q);
  return sub;
}

static dds_entity_t make_reader(dds_entity_t sub, dds_entity_t topic, int32_t depth) {
  dds_qos_t *q = dds_create_qos(); /* as the localhost.xml data_reader profiles of status / plan / result */
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_durability(q, DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, depth);
  const dds_entity_t r = dds_create_reader(sub, topic, q, NULL);
  dds_delete_qos(q);
  return r;
}

static void touch(const char *path) {
  FILE *f = fopen(path, "w");
  if (f != NULL) fclose(f);
}

/* --status-unregister NODE TIMEOUT_MS READY_FILE: NodeStatus samples of NODE, then its instance must become
 * NOT_ALIVE_NO_WRITERS / NOT_ALIVE_DISPOSED through the writer's unregister — Cyclone can turn Fast DDS's
 * key-only unregister into an instance only when the key hash is the key (bounded node_name, ≤ 16 bytes). */
static int status_unregister(dds_entity_t pp, const char *part, const char *node, long timeout_ms, const char *ready) {
  const dds_entity_t sub = make_sub(pp, part);
  const dds_entity_t t = dds_create_topic(pp, &finhil_msg_NodeStatus_desc, "finhil/status", NULL, NULL);
  const dds_entity_t r = make_reader(sub, t, 1);
  if (sub < 0 || t < 0 || r < 0) { fprintf(stderr, "cyclone_sub: cannot create the status reader\n"); return 2; }
  unsigned samples = 0;
  int gone = 0;
  const dds_time_t deadline = dds_time() + DDS_MSECS(timeout_ms);
  while (!gone && dds_time() < deadline) {
    if (ready != NULL) {
      dds_subscription_matched_status_t ms;
      if (dds_get_subscription_matched_status(r, &ms) == DDS_RETCODE_OK && ms.current_count > 0) {
        touch(ready);
        ready = NULL;
      }
    }
    void *buf[1] = {NULL};
    dds_sample_info_t info;
    while (dds_take(r, buf, &info, 1, 1) > 0) {
      const finhil_msg_NodeStatus *st = (const finhil_msg_NodeStatus *)buf[0];
      if (info.valid_data) {
        if (strcmp(st->node_name, node) == 0) ++samples;
      } else if (info.instance_state != DDS_IST_ALIVE && strcmp(st->node_name, node) == 0) {
        gone = 1;
        printf("CYCLONE unregister ok: instance '%s' %s after %u samples\n", st->node_name,
               info.instance_state == DDS_IST_NOT_ALIVE_DISPOSED ? "disposed" : "unregistered (no writers)", samples);
      }
      dds_return_loan(r, buf, 1);
      buf[0] = NULL;
    }
    dds_sleepfor(DDS_MSECS(5));
  }
  if (!gone) fprintf(stderr, "cyclone_sub: FAIL %u status samples of '%s', no unregister/dispose seen\n", samples, node);
  return gone && samples > 0 ? 0 : 1;
}

/* --record N_RUNS TIMEOUT_MS READY_FILE: an outside recorder of a whole suite. Every run's Plan and the RunResult
 * of plant and controller (keyed by run and node) must arrive; prints each run, exits 0 once N_RUNS runs are
 * complete, 1 on timeout. */
static int record_suite(dds_entity_t pp, const char *part, unsigned n_runs, long timeout_ms, const char *ready) {
  const dds_entity_t sub = make_sub(pp, part);
  const dds_entity_t tp = dds_create_topic(pp, &finhil_msg_Plan_desc, "finhil/plan", NULL, NULL);
  const dds_entity_t tr = dds_create_topic(pp, &finhil_msg_RunResult_desc, "finhil/result", NULL, NULL);
  const dds_entity_t rp = make_reader(sub, tp, 1);
  const dds_entity_t rr = make_reader(sub, tr, 1);
  if (sub < 0 || tp < 0 || tr < 0 || rp < 0 || rr < 0) { fprintf(stderr, "cyclone_sub: cannot create readers\n"); return 2; }
  enum { kMax = 64 };
  static char runs[kMax][256];
  static int have_plan[kMax], results[kMax];
  unsigned n = 0, complete = 0;
  const dds_time_t deadline = dds_time() + DDS_MSECS(timeout_ms);
  while (complete < n_runs && dds_time() < deadline) {
    if (ready != NULL) {
      /* ready once both nodes' result writers matched (the bench's plan writer comes later: transient-local) */
      dds_subscription_matched_status_t b;
      if (dds_get_subscription_matched_status(rr, &b) == DDS_RETCODE_OK && b.current_count >= 2) {
        touch(ready);
        ready = NULL;
      }
    }
    for (int topic = 0; topic < 2; ++topic) {
      void *buf[1] = {NULL};
      dds_sample_info_t info;
      const dds_entity_t rd = topic == 0 ? rp : rr;
      while (dds_take(rd, buf, &info, 1, 1) > 0) {
        if (info.valid_data) {
          const char *id = topic == 0 ? ((const finhil_msg_Plan *)buf[0])->run_id : ((const finhil_msg_RunResult *)buf[0])->run_id;
          unsigned i = 0;
          while (i < n && strcmp(runs[i], id) != 0) ++i;
          if (i == n && n < kMax) snprintf(runs[n++], sizeof runs[0], "%s", id);
          if (i < n) {
            const int before = have_plan[i] && results[i] >= 2;
            if (topic == 0) have_plan[i] = 1;
            else ++results[i];
            if (!before && have_plan[i] && results[i] >= 2) {
              ++complete;
              printf("CYCLONE run %s: plan and %d results\n", runs[i], results[i]);
              fflush(stdout);
            }
          }
        }
        dds_return_loan(rd, buf, 1);
        buf[0] = NULL;
      }
    }
    dds_sleepfor(DDS_MSECS(5));
  }
  dds_sleepfor(DDS_MSECS(300));
  if (complete < n_runs) {
    fprintf(stderr, "cyclone_sub: FAIL recorded %u of %u runs completely (%u run ids seen)\n", complete, n_runs, n);
    return 1;
  }
  printf("CYCLONE recorded every run: %u of %u (plan + plant and controller results)\n", complete, n_runs);
  return 0;
}

static int other_modes(int argc, char **argv, int *handled) {
  *handled = argc == 5 && (strcmp(argv[1], "--status-unregister") == 0 || strcmp(argv[1], "--record") == 0);
  if (!*handled) return 0;
  const char *dom = getenv("FINHIL_DDS_DOMAIN");
  const char *part = getenv("FINHIL_DDS_PARTITION");
  const dds_domainid_t domain = (dom && *dom) ? (dds_domainid_t)strtoul(dom, NULL, 10) : 42u;
  if (!part || !*part) part = "finhil";
  const dds_entity_t pp = dds_create_participant(domain, NULL, NULL);
  if (pp < 0) { fprintf(stderr, "cyclone_sub: dds_create_participant: %s\n", dds_strretcode(pp)); return 2; }
  const long timeout_ms = strtol(argv[3], NULL, 10);
  const int rc = strcmp(argv[1], "--record") == 0
                     ? record_suite(pp, part, (unsigned)strtoul(argv[2], NULL, 10), timeout_ms, argv[4])
                     : status_unregister(pp, part, argv[2], timeout_ms, argv[4]);
  dds_delete(pp);
  return rc;
}

int main(int argc, char **argv) {
  int handled = 0;
  const int other = other_modes(argc, argv, &handled);
  if (handled) return other;
  if (argc != 4 && argc != 5) {
    fprintf(stderr, "usage: finhil_cyclone_sub RUN_ID N_BATCHES TIMEOUT_MS [READY_FILE]\n"
                    "       finhil_cyclone_sub --status-unregister NODE TIMEOUT_MS READY_FILE\n"
                    "       finhil_cyclone_sub --record N_RUNS TIMEOUT_MS READY_FILE\n");
    return 2;
  }
  const char *run_id = argv[1];
  const unsigned n_batches = (unsigned)strtoul(argv[2], NULL, 10);
  const long timeout_ms = strtol(argv[3], NULL, 10);
  const char *ready_file = argc == 5 ? argv[4] : NULL;
  const char *dom = getenv("FINHIL_DDS_DOMAIN");
  const char *part = getenv("FINHIL_DDS_PARTITION");
  const dds_domainid_t domain = (dom && *dom) ? (dds_domainid_t)strtoul(dom, NULL, 10) : 42u;
  if (!part || !*part) part = "finhil";

  const dds_entity_t pp = dds_create_participant(domain, NULL, NULL);
  if (pp < 0) { fprintf(stderr, "cyclone_sub: dds_create_participant: %s\n", dds_strretcode(pp)); return 2; }
  dds_qos_t *sqos = dds_create_qos();
  dds_qset_partition1(sqos, part);
  const dds_entity_t sub = dds_create_subscriber(pp, sqos, NULL);
  dds_delete_qos(sqos);

  const dds_entity_t tplan = dds_create_topic(pp, &finhil_msg_Plan_desc, "finhil/plan", NULL, NULL);
  const dds_entity_t ttel = dds_create_topic(pp, &finhil_msg_TelemetryBatch_desc, "finhil/telemetry", NULL, NULL);
  if (sub < 0 || tplan < 0 || ttel < 0) { fprintf(stderr, "cyclone_sub: cannot create subscriber/topics\n"); return 2; }

  dds_qos_t *pq = dds_create_qos();  /* as the localhost.xml data_reader "finhil/plan" */
  dds_qset_reliability(pq, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_durability(pq, DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_history(pq, DDS_HISTORY_KEEP_LAST, 1);
  dds_qos_t *tq = dds_create_qos();  /* as data_reader "finhil/telemetry" */
  dds_qset_reliability(tq, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_durability(tq, DDS_DURABILITY_VOLATILE);
  dds_qset_history(tq, DDS_HISTORY_KEEP_LAST, 1024);
  const dds_entity_t rplan = dds_create_reader(sub, tplan, pq, NULL);
  const dds_entity_t rtel = dds_create_reader(sub, ttel, tq, NULL);
  dds_delete_qos(pq);
  dds_delete_qos(tq);
  if (rplan < 0 || rtel < 0) { fprintf(stderr, "cyclone_sub: cannot create readers\n"); return 2; }

  int plan_ok = 0;
  unsigned char got[64] = {0};
  unsigned n_got = 0;
  const dds_time_t deadline = dds_time() + DDS_MSECS(timeout_ms);
  while ((!plan_ok || n_got < n_batches) && dds_time() < deadline && errors == 0) {
    void *samples[1] = {NULL};
    dds_sample_info_t info;
    if (dds_take(rplan, samples, &info, 1, 1) > 0) {
      if (info.valid_data) plan_ok = check_plan((const finhil_msg_Plan *)samples[0], run_id);
      dds_return_loan(rplan, samples, 1);
    }
    samples[0] = NULL;
    if (dds_take(rtel, samples, &info, 1, 1) > 0) {
      if (info.valid_data) {
        const finhil_msg_TelemetryBatch *b = (const finhil_msg_TelemetryBatch *)samples[0];
        if (check_batch(b, run_id) && b->batch_index < 64 && !got[b->batch_index]) {
          got[b->batch_index] = 1;
          ++n_got;
        }
      }
      dds_return_loan(rtel, samples, 1);
    }
    if (ready_file != NULL) {
      dds_subscription_matched_status_t ms;
      if (dds_get_subscription_matched_status(rtel, &ms) == DDS_RETCODE_OK && ms.current_count > 0) {
        FILE *f = fopen(ready_file, "w");
        if (f != NULL) fclose(f);
        ready_file = NULL;
      }
    }
    dds_sleepfor(DDS_MSECS(5));
  }
  dds_sleepfor(DDS_MSECS(500)); /* let the final ACKNACKs go out: the writer waits for them */
  dds_delete(pp);
  if (errors != 0 || !plan_ok || n_got < n_batches) {
    fprintf(stderr, "cyclone_sub: FAIL plan %s, %u/%u batches, %d mismatches\n", plan_ok ? "ok" : "missing", n_got,
            n_batches, errors);
    return 1;
  }
  printf("CYCLONE ok: Fast DDS plan and %u telemetry batches received by Cyclone DDS, every value matches\n", n_got);
  return 0;
}
