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
 * write every command before fsw_ack.
 *
 * State that survives a cycle goes into one struct registered with the critical data store
 * (fsw_cds_register, below): fsw_ack saves it into the block's CDS region, and a program started
 * on a restored block reads it back with fsw_cds_restore before its first interrupt. */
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

/* ---- Critical data store: the description of a registered state struct ----
 * A type's low 4 bits are its width in bytes (so FSW_CDS_FIELD is a constant expression). */
enum fsw_cds_type {
  FSW_CDS_U8 = 0x11,
  FSW_CDS_I8 = 0x21,
  FSW_CDS_U16 = 0x32,
  FSW_CDS_I16 = 0x42,
  FSW_CDS_U32 = 0x54,
  FSW_CDS_I32 = 0x64,
  FSW_CDS_F32 = 0x74,
  FSW_CDS_U64 = 0x88,
  FSW_CDS_I64 = 0x98,
  FSW_CDS_F64 = 0xA8,
  FSW_CDS_STRUCT = 0xF0 /* count elements of a nested struct, `sub` describing one */
};

/* One member of the state struct (or of a nested struct): `count` elements of `type` at `offset`
 * bytes. Members are listed in increasing offset order and together cover the struct: a gap
 * wider than alignment padding is refused (an undescribed member would not be saved). */
typedef struct fsw_cds_field {
  const char* name; /* in the description hash: a renamed, retyped or reordered member mismatches */
  uint32_t offset;
  uint32_t type;                   /* enum fsw_cds_type */
  uint32_t count;                  /* elements (array members) */
  const struct fsw_cds_field* sub; /* FSW_CDS_STRUCT: the element's description */
  uint32_t nsub;
  uint32_t stride; /* FSW_CDS_STRUCT: sizeof the element */
} fsw_cds_field;

/* A scalar or array member `m` of struct S as `type` (an int member as FSW_CDS_I32 where int is
 * 32 bits); the member's size must be a multiple of the type's width (else it does not compile). */
/* clang-format off */ /* (clang-format 14 moves the stringified #m to column 0) */
#define FSW_CDS_FIELD(S, m, type)                                                                      \
  {                                                                                                    \
    #m, (uint32_t)offsetof(S, m), (uint32_t)(type),                                                    \
        (uint32_t)(sizeof(((S*)0)->m) / ((type)&0xF) +                                                 \
                   0 * sizeof(char[sizeof(((S*)0)->m) % ((type)&0xF) == 0 ? 1 : -1])),                 \
        0, 0, 0                                                                                        \
  }
/* A member `m` of struct S that is an E (or an array of E), E described by desc[] (a static array). */
#define FSW_CDS_STRUCT_FIELD(S, m, E, desc)                                                            \
  {                                                                                                    \
    #m, (uint32_t)offsetof(S, m), (uint32_t)FSW_CDS_STRUCT, (uint32_t)(sizeof(((S*)0)->m) / sizeof(E)), \
        desc, (uint32_t)(sizeof(desc) / sizeof((desc)[0])), (uint32_t)sizeof(E)                        \
  }
/* clang-format on */

/* One open block. Plain data so flight software may place it statically; its fields are the
 * HAL's own. */
typedef struct fsw_hal {
  uint8_t* base;
  uint32_t size;
  uint32_t last_irq; /* the interrupt being handled (acknowledged by fsw_ack) */
  uint32_t overruns; /* interrupts that came and went while the FSW was busy */
  uint32_t mbox_to_fsw, mbox_from_fsw, mbox_slots, mbox_slot_bytes, mbox_stride;
  int spin; /* busy-poll instead of sleeping on the futex */
  /* the critical data store: the region (0 bytes: the interface has none) and the state registered */
  uint32_t cds_offset, cds_size;
  void* cds_state;
  const fsw_cds_field* cds_fields;
  uint32_t cds_nfields;
  uint32_t cds_bytes; /* of the stored form */
  uint64_t cds_hash;  /* of the description */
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
 * ones the simulator applies in lockstep). With a state registered, first saves it into the CDS
 * (so once the simulator sees the acknowledgement of interrupt n, the CDS holds the state after
 * cycle n). */
void fsw_ack(fsw_hal* h);

/* ---- Critical data store (in the manner of cFE's CFE_ES_RegisterCDS / CopyToCDS /
 * RestoreFromCDS) ----
 * The CDS region of the interface file (`cds:`) holds one program's state struct across a
 * restart of the program on a restored block (a checkpoint of the run). Stored form (the region,
 * every word big-endian, the interface's byte order, whatever the processor's):
 *   +0 seq u32 (sequence lock), +4 flags u32 (1 saved, 2 restore pending), +8 bytes u32,
 *   +12 reserved, +16 description hash u64, +24 irq u32 (the interrupt whose cycle it ends),
 *   +28 reserved; from +32 the members in description order, each element big-endian and aligned
 *   to its width within the stored form (zero padding), nested structs element by element.
 * The stored form depends on the description only, never on the compiler's struct layout, so a
 * state saved by the host build restores into the PowerPC build and back.
 *
 *   typedef struct { double integ[3]; uint64_t cycles; int32_t mode; } my_state;
 *   static const fsw_cds_field kMyState[] = {FSW_CDS_FIELD(my_state, integ, FSW_CDS_F64),
 *                                            FSW_CDS_FIELD(my_state, cycles, FSW_CDS_U64),
 *                                            FSW_CDS_FIELD(my_state, mode, FSW_CDS_I32)};
 *   my_state st;  (initialised from argv as on a cold start)
 *   fsw_cds_register(&h, &st, sizeof st, kMyState, 3, err, sizeof err);
 *   r = fsw_cds_restore(&h, err, sizeof err);  (FSW_OK: st is the saved state; FSW_EMPTY: cold start)
 *   then the loop; every change to st before fsw_ack.
 *
 * Registers `state` (state_size bytes, described by fields[nfields]; state and fields must outlive
 * the block's use) so every fsw_ack saves it. Checks the description (types, order, coverage,
 * bounds; nesting at most 4 deep) and that the stored form fits the region. Does not touch the
 * region. FSW_OK or FSW_ERROR with a message. */
int fsw_cds_register(fsw_hal* h, void* state, uint32_t state_size, const fsw_cds_field* fields,
                     uint32_t nfields, char* err, size_t err_len);
/* When the simulator has loaded a block image and marked its CDS restore-pending: copies the
 * stored state into the registered struct (converting the byte order), clears the mark and
 * returns FSW_OK. FSW_EMPTY when nothing is pending (a cold start: the struct is untouched).
 * FSW_ERROR with a message (the struct untouched) when no state is registered, the stored state
 * was taken mid-write, or its description hash or byte count differ from the registered one (saved
 * by another program or another version of it). Call once after fsw_cds_register, before the
 * first fsw_wait_interrupt. */
int fsw_cds_restore(fsw_hal* h, char* err, size_t err_len);
/* The description hash (FNV-1a 64 over names, types, counts and nesting) and stored bytes of a
 * description, as fsw_cds_register computes them (0 bytes if it is malformed). */
uint64_t fsw_cds_description_hash(const fsw_cds_field* fields, uint32_t nfields);
uint32_t fsw_cds_stored_bytes(const fsw_cds_field* fields, uint32_t nfields);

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
