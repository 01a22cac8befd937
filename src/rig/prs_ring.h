/* prs_ring.h — a single-producer/single-consumer ring of fixed-size items.
 *
 * The only channel between the Lua thread and the rig's real-time thread:
 * setpoints go in, samples come out. Storage is allocated once at init;
 * push and pop are wait-free, allocate nothing and take no lock (one
 * acquire load and one release store each), so the real-time side can never
 * block on the Lua side. Capacity is a power of two; head and tail are free-
 * running counters, so full and empty are told apart without a spare slot. */
#ifndef PRS_RING_H
#define PRS_RING_H

#include <stdatomic.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
  _Alignas(64) atomic_size_t head; /* written by the producer */
  _Alignas(64) atomic_size_t tail; /* written by the consumer */
  size_t mask, item;
  unsigned char *buf;
} prs_ring;

/* capacity is rounded up to a power of two; returns 0 on success */
static inline int prs_ring_init(prs_ring *r, size_t capacity, size_t item) {
  size_t n = 1;
  while (n < capacity) n <<= 1;
  r->buf = calloc(n, item);
  if (!r->buf) return -1;
  r->mask = n - 1;
  r->item = item;
  atomic_init(&r->head, 0);
  atomic_init(&r->tail, 0);
  return 0;
}
static inline void prs_ring_free(prs_ring *r) {
  free(r->buf);
  r->buf = NULL;
}
static inline size_t prs_ring_capacity(const prs_ring *r) { return r->mask + 1; }

/* producer side */
static inline int prs_ring_push(prs_ring *r, const void *x) {
  size_t h = atomic_load_explicit(&r->head, memory_order_relaxed);
  size_t t = atomic_load_explicit(&r->tail, memory_order_acquire);
  if (h - t > r->mask) return 0; /* full */
  memcpy(r->buf + (h & r->mask) * r->item, x, r->item);
  atomic_store_explicit(&r->head, h + 1, memory_order_release);
  return 1;
}
static inline size_t prs_ring_space(prs_ring *r) {
  size_t h = atomic_load_explicit(&r->head, memory_order_relaxed);
  size_t t = atomic_load_explicit(&r->tail, memory_order_acquire);
  return r->mask + 1 - (h - t);
}

/* consumer side */
static inline int prs_ring_pop(prs_ring *r, void *x) {
  size_t t = atomic_load_explicit(&r->tail, memory_order_relaxed);
  size_t h = atomic_load_explicit(&r->head, memory_order_acquire);
  if (h == t) return 0; /* empty */
  memcpy(x, r->buf + (t & r->mask) * r->item, r->item);
  atomic_store_explicit(&r->tail, t + 1, memory_order_release);
  return 1;
}
static inline size_t prs_ring_count(prs_ring *r) {
  size_t t = atomic_load_explicit(&r->tail, memory_order_relaxed);
  size_t h = atomic_load_explicit(&r->head, memory_order_acquire);
  return h - t;
}

#endif
