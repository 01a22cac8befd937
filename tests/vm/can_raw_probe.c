/* can_raw_probe — checks the kernel's CAN_RAW behaviour that prsh's socketcan
 * transport relies on, against what linux/can.h, linux/can/raw.h and
 * Documentation/networking/can.rst promise, written without any prsh code so
 * that a bug in the transport cannot hide a wrong assumption about the kernel.
 * Run inside the VM (tests/vm/run-in-vm): can_raw_probe [IFNAME]  (vcan0).
 *
 * What is checked, and why it matters to the rig:
 *  - an exact-id filter (id | EFF | RTR in the mask) passes only standard data
 *    frames of that id: not other ids, not the extended id with the same
 *    number, not remote frames — the master's per-node receive filters;
 *  - frames arrive byte-exact and in order, and a socket does not receive its
 *    own frames by default (CAN_RAW_RECV_OWN_MSGS off);
 *  - SO_TIMESTAMP gives each frame the kernel's receive time: inside the
 *    window [before send, after receive] of CLOCK_REALTIME and non-decreasing
 *    — the rig timestamps its log from it;
 *  - CAN FD frames pass with CAN_RAW_FD_FRAMES, flags with CANFD_FDF added;
 *  - a missing interface is ENODEV (the error the transport must report).
 * Every receive waits with poll() and a deadline, so a lost frame is a failed
 * check, never a hang. */
#include <errno.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <time.h>
#include <unistd.h>

#include "check.h"

static const char *ifname = "vcan0";

static int64_t now_us(void) {
  struct timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

/* A bound CAN_RAW socket, or exit with the cause: these are set-up failures
 * after which no check means anything. */
static int open_raw(const char *name) {
  int s = socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (s < 0) {
    fprintf(stderr, "can_raw_probe: socket(PF_CAN, SOCK_RAW, CAN_RAW): %s%s\n", strerror(errno),
            errno == EAFNOSUPPORT ? " (this kernel has no CAN: run me in the VM, tests/vm/run-in-vm)" : "");
    exit(2);
  }
  struct ifreq ifr;
  memset(&ifr, 0, sizeof ifr);
  snprintf(ifr.ifr_name, sizeof ifr.ifr_name, "%s", name);
  if (ioctl(s, SIOCGIFINDEX, &ifr) < 0) {
    fprintf(stderr, "can_raw_probe: interface %s: %s\n", name, strerror(errno));
    exit(2);
  }
  struct sockaddr_can addr;
  memset(&addr, 0, sizeof addr);
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifr.ifr_ifindex;
  if (bind(s, (struct sockaddr *)&addr, sizeof addr) < 0) {
    fprintf(stderr, "can_raw_probe: bind to %s: %s\n", name, strerror(errno));
    exit(2);
  }
  return s;
}

static void setopt(int s, int level, int opt, const void *v, socklen_t n, const char *what) {
  if (setsockopt(s, level, opt, v, n) < 0) {
    fprintf(stderr, "can_raw_probe: setsockopt %s: %s\n", what, strerror(errno));
    exit(2);
  }
}

static void send_frame(int s, const void *f, size_t n) {
  ssize_t w = write(s, f, n);
  if (w != (ssize_t)n) {
    fprintf(stderr, "can_raw_probe: write of a %zu-byte frame returned %zd: %s\n", n, w, strerror(errno));
    exit(2);
  }
}

/* One frame within timeout_ms: its size (CAN_MTU or CANFD_MTU), 0 on timeout.
 * *ts_us gets the SO_TIMESTAMP receive time, or -1 if there was none. */
static int recv_frame(int s, struct canfd_frame *f, int64_t *ts_us, int timeout_ms) {
  struct pollfd p = {.fd = s, .events = POLLIN};
  int r = poll(&p, 1, timeout_ms);
  if (r <= 0) return 0;
  char ctrl[CMSG_SPACE(sizeof(struct timeval))];
  struct iovec iov = {.iov_base = f, .iov_len = sizeof *f};
  struct msghdr m = {.msg_iov = &iov, .msg_iovlen = 1, .msg_control = ctrl, .msg_controllen = sizeof ctrl};
  ssize_t n = recvmsg(s, &m, 0);
  if (n < 0) {
    fprintf(stderr, "can_raw_probe: recvmsg: %s\n", strerror(errno));
    exit(2);
  }
  *ts_us = -1;
  for (struct cmsghdr *c = CMSG_FIRSTHDR(&m); c; c = CMSG_NXTHDR(&m, c))
    if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMP) {
      struct timeval tv;
      memcpy(&tv, CMSG_DATA(c), sizeof tv);
      *ts_us = (int64_t)tv.tv_sec * 1000000 + tv.tv_usec;
    }
  return (int)n;
}

static struct can_frame classic(canid_t id, const char *hex) {
  struct can_frame f;
  memset(&f, 0, sizeof f);
  f.can_id = id;
  size_t n = strlen(hex) / 2;
  f.len = (uint8_t)n;
  for (size_t i = 0; i < n; i++) {
    unsigned b;
    sscanf(hex + 2 * i, "%2x", &b);
    f.data[i] = (uint8_t)b;
  }
  return f;
}

static int tx, rx;

/* Exact-id filter: of everything sent, only standard data frames 0x123, in
 * order, byte-exact, each with a timestamp in its send/receive window. */
static void test_exact_filter_order_timestamps(void) {
  static const canid_t others[] = {0x124, 0x122, 0x523, /* same low bits, other id */
                                   CAN_EFF_FLAG | 0x123, /* extended id 0x00000123 */
                                   0x123 | CAN_RTR_FLAG, /* remote frame of 0x123 */
                                   CAN_EFF_FLAG | 0x1FFFFFFF};
  const int n_good = 40;
  int64_t prev_ts = 0;
  int got = 0, in_order = 0, exact = 0, stamped = 0, in_window = 0, monotonic = 0;
  for (int k = 0; k < n_good; k++) {
    /* the frames that must be filtered out go first, so a leak shows up as
     * the next frame received instead of the expected one */
    struct can_frame o = classic(others[k % 6], "A5A5");
    if (o.can_id & CAN_RTR_FLAG) o.len = 0;
    send_frame(tx, &o, sizeof o);

    char hex[17];
    snprintf(hex, sizeof hex, "%02X%02X%02X%02X", k, 0x55, 0xAA, 255 - k);
    struct can_frame want = classic(0x123, hex);
    int64_t t_send = now_us();
    send_frame(tx, &want, sizeof want);

    struct canfd_frame f;
    int64_t ts;
    int n = recv_frame(rx, &f, &ts, 2000);
    int64_t t_recv = now_us();
    if (n == 0) {
      CHECK(0, "frame %d (id 0x123) not received within 2 s", k);
      return;
    }
    got++;
    if (n == CAN_MTU && f.can_id == 0x123) in_order++;
    else
      CHECK(0, "frame %d: got id 0x%X (%d bytes) where 0x123 was due: a filtered-out frame came through",
            k, (unsigned)f.can_id, n);
    if (n == CAN_MTU && memcmp(&f, &want, CAN_MTU) == 0) exact++;
    if (ts >= 0) {
      stamped++;
      /* 1 ms of slack for the two clocks reads around a µs-resolution stamp */
      if (ts >= t_send - 1000 && ts <= t_recv + 1000) in_window++;
      else
        CHECK(0, "frame %d: receive timestamp %.6f s outside [%.6f, %.6f]", k, ts / 1e6, t_send / 1e6,
              t_recv / 1e6);
      if (ts >= prev_ts) monotonic++;
      else
        CHECK(0, "frame %d: receive timestamp %.6f before the previous one %.6f", k, ts / 1e6, prev_ts / 1e6);
      prev_ts = ts;
    }
  }
  CHECK(got == n_good, "received %d of %d frames", got, n_good);
  CHECK(in_order == n_good, "%d of %d frames were the expected 0x123", in_order, n_good);
  CHECK(exact == n_good, "%d of %d frames byte-exact (id, len, data, padding)", exact, n_good);
  CHECK(stamped == n_good, "%d of %d frames carried an SCM_TIMESTAMP", stamped, n_good);
  CHECK(in_window == stamped && monotonic == stamped, "timestamps: %d in window, %d monotonic of %d",
        in_window, monotonic, stamped);
  CHECK(llabs(now_us() - prev_ts) < 5 * 1000000, "last timestamp %.6f is not recent (now %.6f)", prev_ts / 1e6,
        now_us() / 1e6);

  /* and nothing else is queued: the last filtered-out frames did not leak */
  struct canfd_frame f;
  int64_t ts;
  struct can_frame o = classic(0x124, "01");
  send_frame(tx, &o, sizeof o);
  int n = recv_frame(rx, &f, &ts, 300);
  CHECK(n == 0, "a frame with id 0x%X came through the exact-id filter of 0x123", (unsigned)f.can_id);
}

/* CAN_RAW_RECV_OWN_MSGS is off by default: the sender sees none of its frames. */
static void test_no_own_frames(void) {
  struct canfd_frame f;
  int64_t ts;
  int n = recv_frame(tx, &f, &ts, 200);
  CHECK(n == 0, "the sending socket received a frame (id 0x%X) although RECV_OWN_MSGS is off",
        (unsigned)f.can_id);
}

/* CAN FD through a socket with CAN_RAW_FD_FRAMES on both ends. */
static void test_fd_frame(void) {
  int on = 1;
  setopt(tx, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on, "CAN_RAW_FD_FRAMES (tx)");
  setopt(rx, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on, "CAN_RAW_FD_FRAMES (rx)");
  struct canfd_frame want;
  memset(&want, 0, sizeof want);
  want.can_id = 0x123;
  want.len = 64;
  want.flags = CANFD_BRS;
  for (int i = 0; i < 64; i++) want.data[i] = (uint8_t)(i * 7 + 3);
  send_frame(tx, &want, sizeof want);
  struct canfd_frame f;
  int64_t ts;
  int n = recv_frame(rx, &f, &ts, 2000);
  CHECK(n == CANFD_MTU, "FD frame: received %d bytes, want CANFD_MTU = %d", n, (int)CANFD_MTU);
  if (n != CANFD_MTU) return;
  CHECK(f.can_id == 0x123 && f.len == 64, "FD frame: id 0x%X len %u", (unsigned)f.can_id, f.len);
  CHECK(memcmp(f.data, want.data, 64) == 0, "FD frame: payload differs");
  /* linux/can.h: CANFD_FDF "is set in all CAN FD frame structures provided by
   * the CAN subsystem"; BRS must survive. */
  CHECK(f.flags == (CANFD_BRS | CANFD_FDF), "FD frame: flags 0x%X, want BRS|FDF = 0x%X", f.flags,
        CANFD_BRS | CANFD_FDF);
}

static void test_missing_interface(void) {
  int s = socket(PF_CAN, SOCK_RAW, CAN_RAW);
  struct ifreq ifr;
  memset(&ifr, 0, sizeof ifr);
  snprintf(ifr.ifr_name, sizeof ifr.ifr_name, "vcan9");
  errno = 0;
  int r = ioctl(s, SIOCGIFINDEX, &ifr);
  CHECK(r < 0 && errno == ENODEV, "SIOCGIFINDEX of vcan9 (absent): r = %d, errno = %s, want ENODEV", r,
        strerror(errno));
  close(s);
}

int main(int argc, char **argv) {
  if (argc > 1) ifname = argv[1];
  tx = open_raw(ifname);
  rx = open_raw(ifname);
  struct can_filter flt = {.can_id = 0x123, .can_mask = CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_SFF_MASK};
  setopt(rx, SOL_CAN_RAW, CAN_RAW_FILTER, &flt, sizeof flt, "CAN_RAW_FILTER");
  int on = 1;
  setopt(rx, SOL_SOCKET, SO_TIMESTAMP, &on, sizeof on, "SO_TIMESTAMP");
  RUN(test_exact_filter_order_timestamps);
  RUN(test_no_own_frames);
  RUN(test_fd_frame);
  RUN(test_missing_interface);
  close(tx);
  close(rx);
  return CHECK_DONE();
}
