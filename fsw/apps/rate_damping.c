/* Rate damping with reaction wheels: on every real-time interrupt, read the gyro and command the
 * wheels so the body feels the control torque T = -K w (K in N m s/rad). A wheel's motor torque
 * tau acts on the wheel and -tau a on the body (a its spin axis), so with the wheel axes as the
 * columns of A the commands are tau = K A^T (A A^T)^-1 w (A = I for three orthogonal wheels).
 *
 *   rate_damping --block NAME [--interface test_rig|fct_robot|tpf] [--gain K] [--timeout-ms T]
 *                [--spin] [--hang-after N]
 *
 * `fast run` also passes --id, --count, --rti-hz and the formation plan (--leader, --centre, --slot,
 * --manoeuvre, --rate), which rate damping accepts and ignores.
 *
 * --hang-after N stops acknowledging after N interrupts (a hung flight computer, for tests) and
 * waits for the end of the run. Built as its own program (FSW_APP_STANDALONE) and as the library
 * entry point rate_damping_main that the simulator runs as a thread: the same code either way.
 *
 * Its one piece of state that survives a cycle, the count of interrupts handled, is registered
 * with the critical data store, so a restarted program on a restored block goes on counting. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fct_robot_rmem.h"
#include "fsw_app.h"
#include "fsw_hal.h"
#include "test_rig_rmem.h"
#include "tpf_rmem.h"

typedef struct {
  const char* name;
  uint64_t hash;
  uint32_t size;
  uint32_t gyro_offset, gyro_size, rate_x, rate_y, rate_z;
  uint32_t wheels_offset, wheels_size;
  int nwheels;
  uint32_t torque[4];
  double alloc[4][3]; /* K-free allocation: tau_i = K * sum_j alloc[i][j] w_j */
} interface_map;

static const interface_map kMaps[] = {
    {"test_rig",
     TEST_RIG_RMEM_LAYOUT_HASH,
     TEST_RIG_RMEM_SIZE,
     TEST_RIG_GYRO_OFFSET,
     TEST_RIG_GYRO_SIZE,
     TEST_RIG_GYRO_RATE_X_OFFSET,
     TEST_RIG_GYRO_RATE_Y_OFFSET,
     TEST_RIG_GYRO_RATE_Z_OFFSET,
     TEST_RIG_WHEELS_OFFSET,
     TEST_RIG_WHEELS_SIZE,
     3,
     {TEST_RIG_WHEELS_RW_X_TORQUE_OFFSET, TEST_RIG_WHEELS_RW_Y_TORQUE_OFFSET,
      TEST_RIG_WHEELS_RW_Z_TORQUE_OFFSET, 0},
     {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0, 0, 0}}},
    {"fct_robot",
     FCT_ROBOT_RMEM_LAYOUT_HASH,
     FCT_ROBOT_RMEM_SIZE,
     FCT_ROBOT_GYRO_OFFSET,
     FCT_ROBOT_GYRO_SIZE,
     FCT_ROBOT_GYRO_RATE_X_OFFSET,
     FCT_ROBOT_GYRO_RATE_Y_OFFSET,
     FCT_ROBOT_GYRO_RATE_Z_OFFSET,
     FCT_ROBOT_WHEELS_OFFSET,
     FCT_ROBOT_WHEELS_SIZE,
     3,
     {FCT_ROBOT_WHEELS_RW_X_TORQUE_OFFSET, FCT_ROBOT_WHEELS_RW_Y_TORQUE_OFFSET,
      FCT_ROBOT_WHEELS_RW_Z_TORQUE_OFFSET, 0},
     {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0, 0, 0}}},
    /* TPF: four wheels on a pyramid, axes (+-1, +-1, 1)/sqrt(3); A A^T = (4/3) I, so the
     * allocation is (3/4) A^T. */
    {"tpf",
     TPF_RMEM_LAYOUT_HASH,
     TPF_RMEM_SIZE,
     TPF_IRU_OFFSET,
     TPF_IRU_SIZE,
     TPF_IRU_RATE_X_OFFSET,
     TPF_IRU_RATE_Y_OFFSET,
     TPF_IRU_RATE_Z_OFFSET,
     TPF_WHEELS_OFFSET,
     TPF_WHEELS_SIZE,
     4,
     {TPF_WHEELS_RW1_TORQUE_OFFSET, TPF_WHEELS_RW2_TORQUE_OFFSET, TPF_WHEELS_RW3_TORQUE_OFFSET,
      TPF_WHEELS_RW4_TORQUE_OFFSET},
     {{0.43301270189221935, 0.43301270189221935, 0.43301270189221935},
      {-0.43301270189221935, 0.43301270189221935, 0.43301270189221935},
      {-0.43301270189221935, -0.43301270189221935, 0.43301270189221935},
      {0.43301270189221935, -0.43301270189221935, 0.43301270189221935}}},
};

/* What survives a cycle (everything else is from argv or rewritten every cycle). */
typedef struct {
  int64_t handled; /* interrupts handled (acknowledged) */
} rate_damping_state;

static const fsw_cds_field kStateFields[] = {FSW_CDS_FIELD(rate_damping_state, handled, FSW_CDS_I64)};

static int usage(const char* why) {
  fprintf(stderr,
          "rate_damping: %s\nusage: rate_damping --block NAME [--interface test_rig|fct_robot|tpf] "
          "[--gain K] [--timeout-ms T] [--spin] [--hang-after N]\n",
          why);
  return 2;
}

int rate_damping_main(int argc, char** argv) {
  const char* block = NULL;
  const char* iface = "test_rig";
  double gain = 1.0;
  long timeout_ms = 10000, hang_after = -1;
  int spin = 0, i;
  const interface_map* m = NULL;
  fsw_hal h;
  char err[256];
  uint8_t gyro[FCT_ROBOT_RMEM_MAX_BLOCK_SIZE > TPF_RMEM_MAX_BLOCK_SIZE ? FCT_ROBOT_RMEM_MAX_BLOCK_SIZE
                                                                       : TPF_RMEM_MAX_BLOCK_SIZE];
  uint8_t cmd[sizeof gyro];
  uint32_t irq = 0;
  rate_damping_state st;

  for (i = 1; i < argc; ++i) {
    const char* a = argv[i];
    const char* v = i + 1 < argc ? argv[i + 1] : NULL;
    if (strcmp(a, "--spin") == 0) {
      spin = 1;
      continue;
    }
    if (v == NULL) return usage("missing value");
    ++i;
    if (strcmp(a, "--block") == 0) {
      block = v;
    } else if (strcmp(a, "--interface") == 0) {
      iface = v;
    } else if (strcmp(a, "--gain") == 0) {
      gain = strtod(v, NULL);
    } else if (strcmp(a, "--timeout-ms") == 0) {
      timeout_ms = strtol(v, NULL, 10);
    } else if (strcmp(a, "--hang-after") == 0) {
      hang_after = strtol(v, NULL, 10);
    } else if (strcmp(a, "--id") == 0 || strcmp(a, "--count") == 0 || strcmp(a, "--rti-hz") == 0 ||
               strcmp(a, "--leader") == 0 || strcmp(a, "--centre") == 0 || strcmp(a, "--slot") == 0 ||
               strcmp(a, "--manoeuvre") == 0 || strcmp(a, "--rate") == 0) {
      /* what `fast run` gives every program (fsw_hosting.h); rate damping needs none of it */
    } else {
      return usage("unknown option");
    }
  }
  if (block == NULL) return usage("--block is required");
  for (i = 0; i < (int)(sizeof kMaps / sizeof kMaps[0]); ++i)
    if (strcmp(kMaps[i].name, iface) == 0) m = &kMaps[i];
  if (m == NULL) return usage("unknown interface");
  if (m->gyro_size > sizeof gyro || m->wheels_size > sizeof cmd)
    return usage("block larger than the buffers");

  if (fsw_open(&h, block, m->hash, m->size, err, sizeof err) != FSW_OK) {
    fprintf(stderr, "rate_damping: %s\n", err);
    return 1;
  }
  fsw_set_spin(&h, spin);
  st.handled = 0;
  if (fsw_cds_register(&h, &st, sizeof st, kStateFields, sizeof kStateFields / sizeof kStateFields[0], err,
                       sizeof err) != FSW_OK ||
      fsw_cds_restore(&h, err, sizeof err) == FSW_ERROR) {
    fprintf(stderr, "rate_damping: %s\n", err);
    fsw_close(&h);
    return 1;
  }
  memset(cmd, 0, sizeof cmd);
  for (;;) {
    double w[3], tau;
    int k;
    const int s = fsw_wait_interrupt(&h, timeout_ms * 1000000L, &irq);
    if (s == FSW_STOP) break;
    if (s == FSW_TIMEOUT) continue;
    if (hang_after >= 0 && st.handled >= hang_after) continue; /* hung: no commands, no acknowledgement */
    fsw_read_block(&h, m->gyro_offset, m->gyro_size, gyro);
    w[0] = fsw_be_get_f64(gyro, m->rate_x);
    w[1] = fsw_be_get_f64(gyro, m->rate_y);
    w[2] = fsw_be_get_f64(gyro, m->rate_z);
    for (k = 0; k < m->nwheels; ++k) {
      tau = gain * (m->alloc[k][0] * w[0] + m->alloc[k][1] * w[1] + m->alloc[k][2] * w[2]);
      fsw_be_put_f64(cmd, m->torque[k], tau);
    }
    fsw_write_block(&h, m->wheels_offset, m->wheels_size, cmd);
    ++st.handled; /* before fsw_ack, which saves the state */
    fsw_ack(&h);
  }
  fsw_close(&h);
  return 0;
}

FSW_APP_MAIN(rate_damping_main)
