/* Counts CPython allocator calls: wraps the RAW, MEM and OBJ domains' allocators,
 * forwards every call to the previous allocator and increments a counter.
 * Built on demand by tools/bench/allocs.py (gcc and the Python headers). */
#include <Python.h>

static PyMemAllocatorEx prev[3];
static unsigned long long calls[3];

static void *c_malloc(void *ctx, size_t n) {
    int d = (int)(intptr_t)ctx; calls[d]++; return prev[d].malloc(prev[d].ctx, n);
}
static void *c_calloc(void *ctx, size_t e, size_t n) {
    int d = (int)(intptr_t)ctx; calls[d]++; return prev[d].calloc(prev[d].ctx, e, n);
}
static void *c_realloc(void *ctx, void *p, size_t n) {
    int d = (int)(intptr_t)ctx; calls[d]++; return prev[d].realloc(prev[d].ctx, p, n);
}
static void c_free(void *ctx, void *p) {
    int d = (int)(intptr_t)ctx; prev[d].free(prev[d].ctx, p);
}

int vecu_alloc_install(void) {
    PyMemAllocatorDomain doms[3] = {PYMEM_DOMAIN_RAW, PYMEM_DOMAIN_MEM, PYMEM_DOMAIN_OBJ};
    for (int d = 0; d < 3; d++) {
        PyMemAllocatorEx a = {(void *)(intptr_t)d, c_malloc, c_calloc, c_realloc, c_free};
        PyMem_GetAllocator(doms[d], &prev[d]);
        PyMem_SetAllocator(doms[d], &a);
    }
    return 0;
}

unsigned long long vecu_alloc_calls(void) { return calls[0] + calls[1] + calls[2]; }
