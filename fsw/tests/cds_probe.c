/* A flight program for the critical-data-store tests (src/fast/rmem/cds_test.cc, cds_ppc_test.cc):
 * a state of every stored type (nested structs and sub-word members included) that every cycle
 * depends on the last, registered with the CDS and restored at start. Against a block of
 * interfaces/test_rig.yaml, on every interrupt it reads the gyro, updates the state, writes the
 * wheel block from it and sends one ISC message (to spacecraft 1) holding the whole stored form
 * of the state's summary, so the outputs of a run prove the state went on as it would have.
 *
 *   cds_probe --block NAME [--timeout-ms T] [--mismatch]
 *
 * --mismatch registers a description that differs from the normal one (one member renamed), to
 * show a restore from another program's state is refused. Exit 0 at the end of the run, 1 when
 * the block will not open or the state will not register or restore (the message on stderr), 2 on
 * a usage error. Built as its own program (FSW_APP_STANDALONE) and as the entry point
 * cds_probe_main the tests run as a thread. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fsw_app.h"
#include "fsw_hal.h"
#include "test_rig_rmem.h"

int cds_probe_main(int argc, char** argv);

typedef struct {
  uint8_t tag[3];
  int16_t s16;
  uint16_t u16;
  int8_t i8;
} probe_inner;

typedef struct {
  double integ[3]; /* integrated gyro rate */
  uint64_t cycles;
  int64_t last_sclk;
  float f32;
  int32_t i32;
  uint32_t msg_seq;
  uint8_t bytes[5];
  probe_inner inner[2];
  double mix;
} probe_state;

static const fsw_cds_field kInner[] = {
    FSW_CDS_FIELD(probe_inner, tag, FSW_CDS_U8), FSW_CDS_FIELD(probe_inner, s16, FSW_CDS_I16),
    FSW_CDS_FIELD(probe_inner, u16, FSW_CDS_U16), FSW_CDS_FIELD(probe_inner, i8, FSW_CDS_I8)};

static const fsw_cds_field kState[] = {FSW_CDS_FIELD(probe_state, integ, FSW_CDS_F64),
                                       FSW_CDS_FIELD(probe_state, cycles, FSW_CDS_U64),
                                       FSW_CDS_FIELD(probe_state, last_sclk, FSW_CDS_I64),
                                       FSW_CDS_FIELD(probe_state, f32, FSW_CDS_F32),
                                       FSW_CDS_FIELD(probe_state, i32, FSW_CDS_I32),
                                       FSW_CDS_FIELD(probe_state, msg_seq, FSW_CDS_U32),
                                       FSW_CDS_FIELD(probe_state, bytes, FSW_CDS_U8),
                                       FSW_CDS_STRUCT_FIELD(probe_state, inner, probe_inner, kInner),
                                       FSW_CDS_FIELD(probe_state, mix, FSW_CDS_F64)};

/* The same struct described with one member under another name: another program's state. */
static const fsw_cds_field kStateRenamed[] = {
    FSW_CDS_FIELD(probe_state, integ, FSW_CDS_F64),
    FSW_CDS_FIELD(probe_state, cycles, FSW_CDS_U64),
    FSW_CDS_FIELD(probe_state, last_sclk, FSW_CDS_I64),
    FSW_CDS_FIELD(probe_state, f32, FSW_CDS_F32),
    FSW_CDS_FIELD(probe_state, i32, FSW_CDS_I32),
    {"sequence", (uint32_t)offsetof(probe_state, msg_seq), FSW_CDS_U32, 1, 0, 0, 0},
    FSW_CDS_FIELD(probe_state, bytes, FSW_CDS_U8),
    FSW_CDS_STRUCT_FIELD(probe_state, inner, probe_inner, kInner),
    FSW_CDS_FIELD(probe_state, mix, FSW_CDS_F64)};

static void step(probe_state* s, const double w[3], int64_t sclk) {
  int k;
  for (k = 0; k < 3; ++k) s->integ[k] += w[k] * 0.01;
  ++s->cycles;
  s->mix = s->mix * 0.75 + s->integ[0] - s->integ[2] * 0.5 + (double)(sclk - s->last_sclk) * 1e-9;
  s->last_sclk = sclk;
  s->f32 = (float)(s->f32 * 0.5f + (float)s->integ[1]);
  s->i32 -= 3 * (int32_t)(s->cycles % 7u);
  ++s->msg_seq;
  for (k = 0; k < 5; ++k) s->bytes[k] = (uint8_t)(s->bytes[k] * 3u + (uint8_t)k + 1u);
  for (k = 0; k < 2; ++k) {
    probe_inner* in = &s->inner[k];
    in->tag[(s->cycles + (uint64_t)k) % 3u] ^= (uint8_t)s->cycles;
    in->s16 = (int16_t)(in->s16 - 1000 + k);
    in->u16 = (uint16_t)(in->u16 * 5u + 7u);
    in->i8 = (int8_t)(in->i8 + (int8_t)(k ? -3 : 5));
  }
}

static int usage(const char* why) {
  fprintf(stderr, "cds_probe: %s\nusage: cds_probe --block NAME [--timeout-ms T] [--mismatch]\n", why);
  return 2;
}

int cds_probe_main(int argc, char** argv) {
  const char* block = NULL;
  long timeout_ms = 10000;
  int mismatch = 0, i;
  fsw_hal h;
  char err[256];
  probe_state st;
  uint8_t gyro[TEST_RIG_GYRO_SIZE], cmd[TEST_RIG_WHEELS_SIZE], msg[64];
  for (i = 1; i < argc; ++i) {
    if (strcmp(argv[i], "--mismatch") == 0) {
      mismatch = 1;
    } else if (strcmp(argv[i], "--block") == 0 && i + 1 < argc) {
      block = argv[++i];
    } else if (strcmp(argv[i], "--timeout-ms") == 0 && i + 1 < argc) {
      timeout_ms = strtol(argv[++i], NULL, 10);
    } else {
      return usage("unknown option");
    }
  }
  if (block == NULL) return usage("--block is required");
  if (fsw_open(&h, block, TEST_RIG_RMEM_LAYOUT_HASH, TEST_RIG_RMEM_SIZE, err, sizeof err) != FSW_OK) {
    fprintf(stderr, "cds_probe: %s\n", err);
    return 1;
  }
  memset(&st, 0, sizeof st);
  st.i32 = 1000;
  st.inner[1].tag[0] = 0x5A;
  if (fsw_cds_register(&h, &st, sizeof st, mismatch ? kStateRenamed : kState,
                       (uint32_t)(sizeof kState / sizeof kState[0]), err, sizeof err) != FSW_OK ||
      fsw_cds_restore(&h, err, sizeof err) == FSW_ERROR) {
    fprintf(stderr, "cds_probe: %s\n", err);
    fsw_close(&h);
    return 1;
  }
  memset(cmd, 0, sizeof cmd);
  for (;;) {
    uint32_t irq = 0;
    double w[3];
    int k;
    const int r = fsw_wait_interrupt(&h, timeout_ms * 1000000L, &irq);
    if (r == FSW_STOP) break;
    if (r != FSW_OK) continue;
    fsw_read_block(&h, TEST_RIG_GYRO_OFFSET, TEST_RIG_GYRO_SIZE, gyro);
    w[0] = test_rig_gyro_rate_x(gyro);
    w[1] = test_rig_gyro_rate_y(gyro);
    w[2] = test_rig_gyro_rate_z(gyro);
    step(&st, w, fsw_sclk_ns(&h));
    test_rig_wheels_set_rw_x_torque(cmd, st.integ[0] + st.mix);
    test_rig_wheels_set_rw_y_torque(cmd, st.integ[1] + (double)st.f32);
    test_rig_wheels_set_rw_z_torque(cmd, st.integ[2] + (double)st.i32);
    fsw_write_block(&h, TEST_RIG_WHEELS_OFFSET, TEST_RIG_WHEELS_SIZE, cmd);
    memset(msg, 0, sizeof msg);
    fsw_be_put_u32(msg, 0, st.msg_seq);
    fsw_be_put_u32(msg, 4, irq);
    fsw_be_put_u64(msg, 8, st.cycles);
    fsw_be_put_i64(msg, 16, st.last_sclk);
    fsw_be_put_f32(msg, 24, st.f32);
    fsw_be_put_i32(msg, 28, st.i32);
    memcpy(msg + 32, st.bytes, 5);
    for (k = 0; k < 2; ++k) {
      memcpy(msg + 40 + 8 * k, st.inner[k].tag, 3);
      fsw_be_put_u32(msg, 43u + 8u * (uint32_t)k,
                     (uint32_t)(uint16_t)st.inner[k].s16 << 16 | st.inner[k].u16);
      msg[47 + 8 * k] = (uint8_t)st.inner[k].i8;
    }
    fsw_be_put_f64(msg, 56, st.mix);
    (void)fsw_isc_send(&h, 1, msg, sizeof msg);
    fsw_ack(&h);
  }
  fsw_close(&h);
  return 0;
}

FSW_APP_MAIN(cds_probe_main)
