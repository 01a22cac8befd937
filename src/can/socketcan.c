/* socketcan.c — the SocketCAN transport (AF_CAN, CAN_RAW).
 *
 * Non-blocking socket: recv uses recvmsg(MSG_DONTWAIT) to get the kernel's
 * receive timestamp (SO_TIMESTAMP) and the drop counter (SO_RXQ_OVFL);
 * send uses MSG_DONTWAIT and treats ENOBUFS (TX queue full — typically no
 * node ACKs) as "frame dropped, counted": a cyclic loop must never block on
 * a bus that stopped, it must notice. Error frames are enabled and decoded
 * (bus-off, controller problems, ACK), counted in the stats, and handed to
 * the caller as frames with PRS_CAN_ERR set so the master can react.
 *
 * Own frames come back (CAN_RAW_RECV_OWN_MSGS) marked MSG_CONFIRM by the
 * kernel: that echo carries the kernel's time of the frame on the bus, which
 * is what the record (t->trace) writes for a sent frame, so a recorded answer
 * never precedes its request. Echoes are taken here and never returned:
 * recv hands out only other senders' frames, told apart by MSG_CONFIRM and
 * never by COB-ID, which is what lets the master notice a second producer
 * of its own COB-IDs. A kernel without the option falls back to stamping a
 * sent frame with the clock after send().
 *
 * Frame times are on CLOCK_MONOTONIC (so timeouts survive wall-clock jumps);
 * the kernel timestamp is realtime and is shifted by the realtime-monotonic
 * offset measured at receive time. The open path distinguishes "this kernel
 * has no CAN" from "no such interface" from "interface down", naming the
 * interface in every message. */
#include "prs_can.h"

#include <errno.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <time.h>
#include <unistd.h>

typedef struct {
  prs_can_transport t;
  int fd;
  char ifname[IFNAMSIZ];
  uint32_t last_ovfl;
  int echo; /* CAN_RAW_RECV_OWN_MSGS is on: sent frames are traced from their echo */
} sc_t;

static const prs_can_ops scops;

static double mono(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double wall(void) {
  struct timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int prs_socketcan_fd(prs_can_transport *t) { return t && t->ops == &scops ? ((sc_t *)t)->fd : -1; }

static int scsend(prs_can_transport *t, const prs_can_frame *f, prs_can_err *e) {
  sc_t *s = (sc_t *)t;
  if (f->len > 8) return prs_can_fail(e, PRS_CAN_EINVAL, "%s: frame length %u > 8", t->name, f->len);
  struct can_frame cf;
  memset(&cf, 0, sizeof cf);
  cf.can_id = f->id;
  cf.can_dlc = f->len;
  memcpy(cf.data, f->data, f->len);
  ssize_t n = send(s->fd, &cf, sizeof cf, MSG_DONTWAIT);
  if (n == (ssize_t)sizeof cf) {
    t->stats.tx++;
    if (t->trace && !s->echo) {
      prs_can_frame c = *f;
      c.t = mono();
      prs_can_trace(t, &c);
    }
    return 0;
  }
  if (n < 0 && (errno == ENOBUFS || errno == EAGAIN || errno == EWOULDBLOCK)) {
    t->stats.tx_dropped++;
    return prs_can_fail(e, PRS_CAN_EAGAIN, "%s: transmit queue full (%s), frame %03X dropped; %llu dropped so far — is any node ACKing?",
                        t->name, strerror(errno), (unsigned)(f->id & PRS_CAN_EFF_MASK), (unsigned long long)t->stats.tx_dropped);
  }
  if (n < 0 && errno == ENETDOWN) return prs_can_fail(e, PRS_CAN_EIO, "%s: interface is down (ip link set %s up)", t->name, s->ifname);
  return prs_can_fail(e, PRS_CAN_EIO, "%s: send: %s", t->name, n < 0 ? strerror(errno) : "short write");
}

static int screcv(prs_can_transport *t, prs_can_frame *f, prs_can_err *e) {
  sc_t *s = (sc_t *)t;
again:;
  struct can_frame cf;
  struct iovec iov = {&cf, sizeof cf};
  union {
    char buf[CMSG_SPACE(sizeof(struct timeval)) + CMSG_SPACE(sizeof(uint32_t))];
    struct cmsghdr align;
  } ctl;
  struct msghdr mh;
  memset(&mh, 0, sizeof mh);
  mh.msg_iov = &iov;
  mh.msg_iovlen = 1;
  mh.msg_control = ctl.buf;
  mh.msg_controllen = sizeof ctl.buf;
  ssize_t n = recvmsg(s->fd, &mh, MSG_DONTWAIT);
  if (n < 0) {
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return 0;
    prs_can_fail(e, PRS_CAN_EIO, "%s: recvmsg: %s", t->name, strerror(errno));
    return -PRS_CAN_EIO;
  }
  if (n != (ssize_t)sizeof cf) {
    prs_can_fail(e, PRS_CAN_EPROTO, "%s: received %zd bytes, expected a %zu-byte can_frame (CAN FD frame?)", t->name, n, sizeof cf);
    return -PRS_CAN_EPROTO;
  }
  double now_m = mono(), tt = now_m;
  for (struct cmsghdr *c = CMSG_FIRSTHDR(&mh); c; c = CMSG_NXTHDR(&mh, c)) {
    if (c->cmsg_level != SOL_SOCKET) continue;
    if (c->cmsg_type == SO_TIMESTAMP) {
      struct timeval tv;
      memcpy(&tv, CMSG_DATA(c), sizeof tv);
      double rt = (double)tv.tv_sec + 1e-6 * (double)tv.tv_usec;
      tt = rt - (wall() - now_m);
      if (tt > now_m) tt = now_m;
    } else if (c->cmsg_type == SO_RXQ_OVFL) {
      uint32_t ov;
      memcpy(&ov, CMSG_DATA(c), sizeof ov);
      if (ov != s->last_ovfl) t->stats.rx_dropped += (uint32_t)(ov - s->last_ovfl);
      s->last_ovfl = ov;
    }
  }
  memset(f, 0, sizeof *f);
  f->id = cf.can_id;
  f->len = cf.can_dlc > 8 ? 8 : cf.can_dlc;
  memcpy(f->data, cf.data, f->len);
  f->t = tt;
  if (mh.msg_flags & MSG_CONFIRM) {
    /* our own frame, back from the kernel with its time on the bus */
    t->stats.tx_echo++;
    prs_can_trace(t, f);
    goto again;
  }
  t->stats.rx++;
  if (f->id & PRS_CAN_ERR) {
    t->stats.err_frames++;
    t->stats.last_err_class = f->id & CAN_ERR_MASK;
    if (f->id & CAN_ERR_BUSOFF) t->stats.bus_off = 1;
    if (f->id & CAN_ERR_RESTARTED) t->stats.bus_off = 0;
  }
  prs_can_trace(t, f);
  return 1;
}

static int scwait(prs_can_transport *t, double deadline) {
  sc_t *s = (sc_t *)t;
  double left = deadline - mono();
  int ms = left <= 0 ? 0 : left > 3600 ? 3600000 : (int)(left * 1000.0 + 0.999);
  struct pollfd p = {s->fd, POLLIN, 0};
  int r = poll(&p, 1, ms);
  return r > 0;
}

static double scnow(prs_can_transport *t) {
  (void)t;
  return mono();
}

static int scfilter(prs_can_transport *t, const uint32_t *ids, int n, prs_can_err *e) {
  sc_t *s = (sc_t *)t;
  if (n < 0 || n > 512) return prs_can_fail(e, PRS_CAN_EINVAL, "%s: %d filters (0..512 allowed)", t->name, n);
  struct can_filter flt[512];
  int k = n;
  if (n == 0) {
    flt[0].can_id = 0;
    flt[0].can_mask = 0;
    k = 1;
  }
  for (int i = 0; i < n; i++) {
    flt[i].can_id = ids[i] & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_EFF_MASK);
    /* exact match, including the frame format and RTR bit */
    flt[i].can_mask = (ids[i] & CAN_EFF_FLAG) ? (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_EFF_MASK)
                                              : (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_SFF_MASK);
  }
  if (setsockopt(s->fd, SOL_CAN_RAW, CAN_RAW_FILTER, flt, (socklen_t)(sizeof flt[0] * (size_t)k)) < 0)
    return prs_can_fail(e, PRS_CAN_EIO, "%s: setting %d receive filters: %s", t->name, n, strerror(errno));
  return 0;
}

static void scclose(prs_can_transport *t) {
  sc_t *s = (sc_t *)t;
  close(s->fd);
  free(s);
}

static const prs_can_ops scops = {scsend, screcv, scwait, scnow, scfilter, scclose};

prs_can_transport *prs_socketcan_open(const char *ifname, prs_can_err *e) {
  if (!ifname || !*ifname) {
    prs_can_fail(e, PRS_CAN_EINVAL, "socketcan: no interface named (socketcan:<ifname>, e.g. socketcan:can0)");
    return NULL;
  }
  if (strlen(ifname) >= IFNAMSIZ) {
    prs_can_fail(e, PRS_CAN_EINVAL, "socketcan:%.40s: interface name longer than %d characters", ifname, IFNAMSIZ - 1);
    return NULL;
  }
  int fd = socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    int er = errno;
    if (er == EAFNOSUPPORT || er == EPROTONOSUPPORT || er == EINVAL)
      prs_can_fail(e, PRS_CAN_ENODEV,
                   "socketcan:%s: this kernel has no SocketCAN (socket(AF_CAN, CAN_RAW): %s); load the modules "
                   "(modprobe can can-raw) or use the virtual bus",
                   ifname, strerror(er));
    else
      prs_can_fail(e, PRS_CAN_EIO, "socketcan:%s: socket(AF_CAN, CAN_RAW): %s", ifname, strerror(er));
    return NULL;
  }
  struct ifreq ifr;
  memset(&ifr, 0, sizeof ifr);
  memcpy(ifr.ifr_name, ifname, strlen(ifname));
  if (ioctl(fd, SIOCGIFINDEX, &ifr) < 0) {
    int er = errno;
    close(fd);
    if (er == ENODEV)
      prs_can_fail(e, PRS_CAN_ENODEV,
                   "socketcan:%s: no such interface (ip link show; for a virtual one: ip link add dev %s type vcan && ip link set %s up)",
                   ifname, ifname, ifname);
    else
      prs_can_fail(e, PRS_CAN_EIO, "socketcan:%s: looking up the interface: %s", ifname, strerror(er));
    return NULL;
  }
  int index = ifr.ifr_ifindex;
  if (ioctl(fd, SIOCGIFFLAGS, &ifr) == 0 && !(ifr.ifr_flags & IFF_UP)) {
    close(fd);
    prs_can_fail(e, PRS_CAN_ENODEV, "socketcan:%s: interface is down (ip link set %s up)", ifname, ifname);
    return NULL;
  }
  can_err_mask_t em = CAN_ERR_TX_TIMEOUT | CAN_ERR_LOSTARB | CAN_ERR_CRTL | CAN_ERR_PROT | CAN_ERR_TRX | CAN_ERR_ACK |
                      CAN_ERR_BUSOFF | CAN_ERR_BUSERROR | CAN_ERR_RESTARTED;
  int one = 1;
  if (setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &em, sizeof em) < 0 ||
      setsockopt(fd, SOL_SOCKET, SO_TIMESTAMP, &one, sizeof one) < 0 ||
      setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one) < 0) {
    int er = errno;
    close(fd);
    prs_can_fail(e, PRS_CAN_EIO, "socketcan:%s: setsockopt: %s", ifname, strerror(er));
    return NULL;
  }
  /* a deep receive queue: a slow moment of the reader must not cost an EMCY.
   * SO_RCVBUFFORCE needs CAP_NET_ADMIN; SO_RCVBUF is capped by rmem_max. Best effort. */
  int rcv = 4 << 20;
  if (setsockopt(fd, SOL_SOCKET, SO_RCVBUFFORCE, &rcv, sizeof rcv) < 0) setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcv, sizeof rcv);
  struct sockaddr_can addr;
  memset(&addr, 0, sizeof addr);
  addr.can_family = AF_CAN;
  addr.can_ifindex = index;
  if (bind(fd, (struct sockaddr *)&addr, sizeof addr) < 0) {
    int er = errno;
    close(fd);
    prs_can_fail(e, PRS_CAN_EIO, "socketcan:%s: bind: %s", ifname, strerror(er));
    return NULL;
  }
  sc_t *s = calloc(1, sizeof *s);
  if (!s) {
    close(fd);
    prs_can_fail(e, PRS_CAN_ENOMEM, "socketcan:%s: out of memory", ifname);
    return NULL;
  }
  /* own frames back, for their kernel time (see the top of the file) */
  s->echo = setsockopt(fd, SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &one, sizeof one) == 0;
  s->t.ops = &scops;
  snprintf(s->t.name, sizeof s->t.name, "socketcan:%s", ifname);
  s->t.epoch = wall() - mono();
  s->fd = fd;
  snprintf(s->ifname, sizeof s->ifname, "%s", ifname);
  return &s->t;
}
