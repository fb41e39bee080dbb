/*
 * collisense_service.h: the shared-memory messages of `collisense serve`, for C and C++
 * peers (and the layout a Python ctypes.Structure must match).
 *
 * Transport: iceoryx2 publish/subscribe, ipc service variant.
 *   <prefix>/joint_state   payload collisense_joint_state_t, type name "collisense::JointState"
 *                          the controller publishes one per control cycle
 *   <prefix>/monitor       payload collisense_monitor_t, type name "collisense::MonitorOutput"
 *                          the service answers every joint state with one
 *   <prefix>/detection     iceoryx2 event: id 1 (COLLISENSE_EVENT_COLLISION) on each new
 *                          detection; the <prefix>/monitor answer with new_collision = 1 has
 *                          the details (answers flagged REPLACED come from a replaced
 *                          publisher and carry no estimate)
 *   <prefix>/reset         iceoryx2 event: any id clears the latched collision
 *   <prefix>/input         iceoryx2 event: optional; a publisher that notifies it after each
 *                          send wakes the service at once (else it polls every poll_us)
 * <prefix> is "collisense" unless the service's config says otherwise.
 *
 * Service settings (iceoryx2 checks them when a service is opened; whoever comes first
 * creates it, so a peer that may start before `collisense serve` must ask for at least):
 *   <prefix>/joint_state  subscriber_max_buffer_size 512, max_publishers 4,
 *                         max_subscribers 4, safe overflow on
 *   <prefix>/monitor      subscriber_max_buffer_size 1024, max_subscribers 8, safe overflow on
 * With safe overflow a full buffer drops its oldest sample: a slow reader loses samples (the
 * gaps show in seq), it never blocks the writer.
 *
 * All integers are little-endian as the host; every field is naturally aligned and the
 * structs have no implicit padding (the _reserved fields are explicit). The Rust structs in
 * crates/collisense-service/src/messages.rs are checked against this file by a test that
 * compiles it.
 *
 * Times are CLOCK_MONOTONIC nanoseconds. seq counts control cycles (+1 per cycle): a gap
 * is a missed cycle, and the observers integrate over the real time between samples.
 */
#ifndef COLLISENSE_SERVICE_H
#define COLLISENSE_SERVICE_H

#include <stdint.h>

#define COLLISENSE_MAX_DOF 16
#define COLLISENSE_LINK_NAME_LEN 48

/* collisense_joint_state_t.fields: which arrays the sender filled. */
#define COLLISENSE_FIELD_Q         (1u << 0) /* required */
#define COLLISENSE_FIELD_QD        (1u << 1) /* required */
#define COLLISENSE_FIELD_THETA     (1u << 2) /* missing: q is used */
#define COLLISENSE_FIELD_THETA_DOT (1u << 3) /* missing: qd is used */
#define COLLISENSE_FIELD_TAU_M     (1u << 4) /* missing: tau_j is used */
#define COLLISENSE_FIELD_TAU_J     (1u << 5) /* missing: tau_m is used; one torque required */
#define COLLISENSE_FIELD_QDD       (1u << 6)

typedef struct collisense_joint_state {
    uint64_t seq;                            /*   0 cycle counter of the sender */
    uint64_t stamp_ns;                       /*   8 monotonic time of the sample */
    uint32_t dof;                            /*  16 joints filled (= the model's) */
    uint32_t fields;                         /*  20 COLLISENSE_FIELD_* bits */
    double q[COLLISENSE_MAX_DOF];            /*  24 link position [rad] */
    double qd[COLLISENSE_MAX_DOF];           /* 152 link velocity [rad/s] */
    double qdd[COLLISENSE_MAX_DOF];          /* 280 link acceleration [rad/s^2] */
    double theta[COLLISENSE_MAX_DOF];        /* 408 motor position, link side [rad] */
    double theta_dot[COLLISENSE_MAX_DOF];    /* 536 motor velocity [rad/s] */
    double tau_m[COLLISENSE_MAX_DOF];        /* 664 motor torque [N m] */
    double tau_j[COLLISENSE_MAX_DOF];        /* 792 joint torque [N m] */
} collisense_joint_state_t;                  /* 920 bytes, alignment 8 */

/* collisense_monitor_t.status: what happened to the answered sample (0: all well). */
#define COLLISENSE_STATUS_NON_FINITE        (1u << 0) /* refused: NaN or infinity */
#define COLLISENSE_STATUS_OUT_OF_RANGE      (1u << 1) /* refused: beyond physical range */
#define COLLISENSE_STATUS_WRONG_DOF         (1u << 2) /* refused: dof != the model's */
#define COLLISENSE_STATUS_BAD_TIME          (1u << 3) /* refused: time does not advance, or jumps
                                                         > max_gap_ms, not yet confirmed */
#define COLLISENSE_STATUS_GAP               (1u << 4) /* `gap` cycles missed before it */
#define COLLISENSE_STATUS_DUPLICATE         (1u << 5) /* same seq again: not processed */
#define COLLISENSE_STATUS_REORDERED         (1u << 6) /* older than the last: not processed */
#define COLLISENSE_STATUS_RESTARTED         (1u << 7) /* stream restarted (new publisher, seq counting
                                                         again, a confirmed time jump > max_gap_ms):
                                                         observer re-initialised, a latched
                                                         collision kept */
#define COLLISENSE_STATUS_RECORDING_DROPPED (1u << 8) /* the MCAP recorder dropped samples */
#define COLLISENSE_STATUS_MISSING_FIELDS    (1u << 9) /* refused: q, qd or a torque missing */
#define COLLISENSE_STATUS_REPLACED          (1u << 10) /* refused: from a publisher a newer one replaced */
/* A refused sample's answer: residual NaN, has_wrench = has_point = 0, the detection fields
 * those of the last good answer. */

#define COLLISENSE_EVENT_COLLISION 1

typedef struct collisense_monitor {
    uint64_t seq;                            /*   0 seq of the answered joint state */
    uint64_t stamp_ns;                       /*   8 its stamp_ns */
    uint64_t sent_ns;                        /*  16 monotonic time the answer was sent */
    uint64_t collision_stamp_ns;             /*  24 first crossing of the latched collision, 0 if none */
    uint64_t gap;                            /*  32 cycles missed right before this sample */
    uint64_t received;                       /*  40 samples received since start */
    uint64_t refused;                        /*  48 samples refused since start */
    uint64_t missed;                         /*  56 cycles missed since start */
    uint32_t status;                         /*  64 COLLISENSE_STATUS_* bits */
    uint32_t dof;                            /*  68 joints in residual */
    uint32_t collision_joints;               /*  72 bit i: joint i crossed its collision level */
    uint32_t contact_joints;                 /*  76 bit i: joint i above its contact level now */
    uint8_t collision;                       /*  80 1 while a collision is latched */
    uint8_t new_collision;                   /*  81 1 on the detecting sample */
    uint8_t contact;                         /*  82 1 while some joint is above contact level */
    uint8_t consistent;                      /*  83 flagged joints consistent with one link (58) */
    uint8_t has_wrench;                      /*  84 force/moment valid */
    uint8_t has_point;                       /*  85 point valid */
    uint8_t scalar;                          /*  86 energy observers: only residual[0] */
    uint8_t _reserved0;                      /*  87 */
    int32_t contact_body;                    /*  88 isolated moving body (0-based), -1 none */
    uint32_t _reserved1;                     /*  92 */
    double residual[COLLISENSE_MAX_DOF];     /*  96 mu [N m] (or [W]); NaN when refused */
    double force[3];                         /* 224 contact force, world [N] */
    double moment[3];                        /* 248 moment at the link frame, world-aligned [N m] */
    double point[3];                         /* 272 contact point candidate, world [m] */
    char contact_link[COLLISENSE_LINK_NAME_LEN]; /* 296 isolated link's URDF name, NUL-terminated */
} collisense_monitor_t;                      /* 344 bytes, alignment 8 */

#endif /* COLLISENSE_SERVICE_H */
