/* The flight software's half of the byte-order test (src/fast/rmem/ppc_test.cc): built
 * for the host and for PowerPC from this one source, run against a block of
 * interfaces/test_rig.yaml that the simulator side has filled (regs.word = 0x01020304, gyro.rate_x
 * = 1.0). Reads both through the HAL and the generated accessors, writes 0x01020304 into
 * regs_fsw.word, and prints what it saw:
 *   fsw_byte_order: big-endian build, regs.word 0x01020304, gyro.rate_x 1, wrote regs_fsw.word
 * Exit 0 when both reads were right, 1 when not, 2 when the block would not open. */
#include <inttypes.h>
#include <stdio.h>
#include <string.h>

#include "fsw_hal.h"
#include "test_rig_rmem.h"

int main(int argc, char** argv) {
  fsw_hal h;
  char err[256];
  uint8_t regs[TEST_RIG_REGS_SIZE], gyro[TEST_RIG_GYRO_SIZE], out[TEST_RIG_REGS_FSW_SIZE];
  const uint32_t probe = 0x01020304u;
  uint8_t native[4];
  uint32_t word;
  double rate;
  if (argc != 2) {
    fprintf(stderr, "usage: fsw_byte_order BLOCK\n");
    return 2;
  }
  if (fsw_open(&h, argv[1], TEST_RIG_RMEM_LAYOUT_HASH, TEST_RIG_RMEM_SIZE, err, sizeof err) != FSW_OK) {
    fprintf(stderr, "fsw_byte_order: %s\n", err);
    return 2;
  }
  memcpy(native, &probe, sizeof native);
  fsw_read_block(&h, TEST_RIG_REGS_OFFSET, TEST_RIG_REGS_SIZE, regs);
  fsw_read_block(&h, TEST_RIG_GYRO_OFFSET, TEST_RIG_GYRO_SIZE, gyro);
  word = test_rig_regs_word(regs);
  rate = test_rig_gyro_rate_x(gyro);
  memset(out, 0, sizeof out);
  test_rig_regs_fsw_set_word(out, 0x01020304u);
  fsw_write_block(&h, TEST_RIG_REGS_FSW_OFFSET, TEST_RIG_REGS_FSW_SIZE, out);
  printf("fsw_byte_order: %s build, regs.word 0x%08" PRIx32 ", gyro.rate_x %.17g, wrote regs_fsw.word\n",
         native[0] == 0x01 ? "big-endian" : "little-endian", word, rate);
  fsw_close(&h);
  return word == 0x01020304u && rate == 1.0 ? 0 : 1;
}
