/* The flight-software HAL (DESIGN.md section 5): what flight software uses to reach its
 * devices through a reflective-memory block, exactly as it would reach the hardware's registers.
 * C11, no simulator header, no allocation, no global state (several FSW instances may run as
 * threads of one process), builds for the host and for 32-bit big-endian PowerPC alike.
 *
 * Registers are big-endian with the widths of the interface file; the generated header
 * (<vehicle>_rmem.h, from interfaces/<vehicle>.yaml) gives their offsets, the layout hash and
 * accessors over block images. A typical loop:
 *
 *   fsw_hal h;
 *   char err[256];
 *   if (fsw_open(&h, name, FCT_ROBOT_RMEM_LAYOUT_HASH, FCT_ROBOT_RMEM_SIZE, err, sizeof err) != FSW_OK) ...
 *   for (;;) {
 *     uint32_t irq;
 *     int s = fsw_wait_interrupt(&h, timeout_ns, &irq);      (FSW_OK, FSW_TIMEOUT or FSW_STOP)
 *     if (s == FSW_STOP) break;
 *     fsw_read_block(&h, FCT_ROBOT_GYRO_OFFSET, FCT_ROBOT_GYRO_SIZE, gyro);   (never torn)
 *     fct_robot_wheels_set_rw_x_torque(cmd, ...);
 *     fsw_write_block(&h, FCT_ROBOT_WHEELS_OFFSET, FCT_ROBOT_WHEELS_SIZE, cmd);
 *     fsw_ack(&h);
 *   }
 *   fsw_close(&h);
 *
 * In lockstep the simulator reads the command blocks once the FSW acknowledges the interrupt, so
 * write every command before fsw_ack. */
#ifndef FSW_HAL_H
#define FSW_HAL_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define FSW_RMEM_MAGIC 0x524D454Du /* "RMEM" */
#define FSW_RMEM_VERSION 1u

enum fsw_status {
  FSW_OK = 0,
  FSW_TIMEOUT = 1, /* no interrupt within the timeout */
  FSW_STOP = 2,    /* the run ended: leave the loop */
  FSW_EMPTY = 3,   /* no message */
  FSW_FULL = 4,    /* mailbox full: message not sent */
  FSW_TOO_BIG = 5, /* message larger than a mailbox slot (or the receive buffer) */
  FSW_ERROR = -1
};

/* One open block. Plain data so flight software may place it statically; its fields are the
 * HAL's own. */
typedef struct fsw_hal {
  uint8_t* base;
  uint32_t size;
  uint32_t last_irq; /* the interrupt being handled (acknowledged by fsw_ack) */
  uint32_t overruns; /* interrupts that came and went while the FSW was busy */
  uint32_t mbox_to_fsw, mbox_from_fsw, mbox_slots, mbox_slot_bytes, mbox_stride;
  int spin; /* busy-poll instead of sleeping on the futex */
} fsw_hal;

/* Opens the POSIX shared-memory block `name` ("/fast.RUN.SPACECRAFT.rmem") and checks, with the
 * simulator's messages (written to err): owner (our uid), mode 0600, size == expected_size, magic,
 * version, header size and layout_hash (FOO_RMEM_LAYOUT_HASH of the generated header). Records
 * our pid in the block. Returns FSW_OK or FSW_ERROR. */
int fsw_open(fsw_hal* h, const char* name, uint64_t layout_hash, uint32_t expected_size, char* err,
             size_t err_len);
void fsw_close(fsw_hal* h);
/* Busy-polls (spin != 0) or sleeps on the futex (0, the default) in fsw_wait_interrupt. */
void fsw_set_spin(fsw_hal* h, int spin);

/* Waits for the next real-time interrupt (timeout_ns < 0: forever; 0: poll). On FSW_OK *irq is
 * its number; interrupts missed since the last one are added to h->overruns and reported to the
 * simulator. Returns FSW_STOP once the simulator has ended the run. */
int fsw_wait_interrupt(fsw_hal* h, int64_t timeout_ns, uint32_t* irq);
/* Acknowledges the interrupt last returned by fsw_wait_interrupt (commands written by now are the
 * ones the simulator applies in lockstep). */
void fsw_ack(fsw_hal* h);

/* Copies the register block at `offset` (`size` bytes, from the generated header) into `image`
 * under its sequence lock: the copy is one consistent sample, never torn. Returns the retries. */
int fsw_read_block(const fsw_hal* h, uint32_t offset, uint32_t size, void* image);
/* Publishes `image` (bytes 0..7, the sequence word, are ignored) to a command block. */
void fsw_write_block(fsw_hal* h, uint32_t offset, uint32_t size, const void* image);

/* The SCLK register, ns, and the simulation tick it was written at. */
int64_t fsw_sclk_ns(const fsw_hal* h);
int64_t fsw_sclk_tick(const fsw_hal* h);

/* Sends an ISC message to spacecraft `to`, time-tagged with the SCLK register. FSW_OK, FSW_FULL or
 * FSW_TOO_BIG. */
int fsw_isc_send(fsw_hal* h, uint32_t to, const void* data, uint32_t size);
/* Takes the next received message into buf (capacity cap). FSW_OK, FSW_EMPTY or FSW_TOO_BIG (the
 * message stays queued). */
int fsw_isc_receive(fsw_hal* h, uint32_t* from, int64_t* sclk_ns, void* buf, uint32_t cap, uint32_t* size);
/* The same, with the receive time stamp: *rx_sclk_ns is this spacecraft's SCLK when the message
 * arrived (sub-millisecond, as a radio's receive time stamp latched from the clock), so a round
 * trip of time-tagged messages measures clock offsets to far better than the 1 ms register. */
int fsw_isc_receive_at(fsw_hal* h, uint32_t* from, int64_t* sclk_ns, int64_t* rx_sclk_ns, void* buf,
                       uint32_t cap, uint32_t* size);

/* Raw big-endian 32-bit register at an absolute offset (bring-up and the byte-order test). */
uint32_t fsw_read_u32(const fsw_hal* h, uint32_t offset);
void fsw_write_u32(fsw_hal* h, uint32_t offset, uint32_t value);

#ifdef __cplusplus
}
#endif

#endif /* FSW_HAL_H */
