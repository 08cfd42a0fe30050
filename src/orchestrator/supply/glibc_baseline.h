/* The glibc baseline of every binary hapticfmu compiles: glibc 2.17 (manylinux2014's).
 *
 * Force-included (`cc -include`, orchestrator.supply.glibc) ahead of every source we compile: the
 * runtime in every FMU, the 6-DOF plant's kernel, the master's stepper. Linked on a newer
 * glibc, a reference binds to the newest version of its symbol (memcpy@GLIBC_2.14,
 * glob@GLIBC_2.27, exp@GLIBC_2.29, dlopen@GLIBC_2.34) and the binary then refuses to load on
 * an older glibc ("version `GLIBC_2.34' not found"). glibc keeps the old versions of these
 * symbols; each directive below binds our references to the old one, under gcc or clang, on
 * any glibc. What has no old version is kept out of our sources (stat, fstat, lstat are 2.33:
 * access() tells a directory from a file). The build reads every binary it made and warns of
 * any symbol that still needs more than 2.17 (orchestrator.supply.glibc.check).
 *
 * Why not a toolchain that targets an old glibc (zig cc -target x86_64-linux-gnu.2.17): the
 * FMUs are compiled on the user's machine by the user's compiler, which the runtime needs
 * anyway; a 50 MB compiler in every install for a handful of symbols is not worth it.
 *
 * This header includes nothing: it comes before the sources' own _GNU_SOURCE. Only x86-64
 * (the FMI binaries/linux64 platform) is pinned; elsewhere the build's check still warns. */
#ifndef HAPTICFMU_GLIBC_BASELINE_H
#define HAPTICFMU_GLIBC_BASELINE_H

#if defined(__linux__) && defined(__x86_64__) && defined(__LP64__) && defined(__has_include)
#if __has_include(<gnu/libc-version.h>) /* glibc, not musl */

/* `.symver ours, theirs@VERSION`: every reference to `ours` in this object binds to that
 * version of `theirs`. A directive for a function the file never calls adds nothing. */
#define HAPTICFMU_BIND(ours, theirs, version) \
    __asm__(".symver " #ours "," #theirs "@" version);
#define HAPTICFMU_OLD(symbol, version) HAPTICFMU_BIND(symbol, symbol, version)

HAPTICFMU_OLD(memcpy, "GLIBC_2.2.5")    /* 2.14: the memmove-safe one is the old */
HAPTICFMU_OLD(glob, "GLIBC_2.2.5")      /* 2.27 */
HAPTICFMU_OLD(glob64, "GLIBC_2.2.5")
HAPTICFMU_BIND(fcntl64, fcntl, "GLIBC_2.2.5") /* 2.28, under _FILE_OFFSET_BITS=64: one on LP64 */

/* libdl moved into libc in 2.34 (the build links libdl.so.2 for older glibc) */
HAPTICFMU_OLD(dlopen, "GLIBC_2.2.5")
HAPTICFMU_OLD(dlsym, "GLIBC_2.2.5")
HAPTICFMU_OLD(dlvsym, "GLIBC_2.2.5")
HAPTICFMU_OLD(dladdr, "GLIBC_2.2.5")
HAPTICFMU_OLD(dladdr1, "GLIBC_2.3.3")
HAPTICFMU_OLD(dlinfo, "GLIBC_2.3.3")
HAPTICFMU_OLD(dlclose, "GLIBC_2.2.5")
HAPTICFMU_OLD(dlerror, "GLIBC_2.2.5")

/* libpthread moved into libc in 2.34 too (the build links libpthread.so.0) */
HAPTICFMU_OLD(pthread_create, "GLIBC_2.2.5")
HAPTICFMU_OLD(pthread_join, "GLIBC_2.2.5")
HAPTICFMU_OLD(pthread_detach, "GLIBC_2.2.5")
HAPTICFMU_OLD(pthread_once, "GLIBC_2.2.5")
HAPTICFMU_OLD(pthread_key_create, "GLIBC_2.2.5")
HAPTICFMU_OLD(pthread_key_delete, "GLIBC_2.2.5")
HAPTICFMU_OLD(pthread_getspecific, "GLIBC_2.2.5")
HAPTICFMU_OLD(pthread_setspecific, "GLIBC_2.2.5")
HAPTICFMU_OLD(pthread_mutex_trylock, "GLIBC_2.2.5")
HAPTICFMU_OLD(pthread_mutexattr_init, "GLIBC_2.2.5")
HAPTICFMU_OLD(pthread_mutexattr_settype, "GLIBC_2.2.5")
HAPTICFMU_OLD(pthread_mutexattr_destroy, "GLIBC_2.2.5")

/* libm's new exp/log/pow (2.29; float ones 2.27): the old versions are wrappers around the
 * same code that add only SVID error handling, so results are the same bits */
HAPTICFMU_OLD(exp, "GLIBC_2.2.5")
HAPTICFMU_OLD(exp2, "GLIBC_2.2.5")
HAPTICFMU_OLD(log, "GLIBC_2.2.5")
HAPTICFMU_OLD(log2, "GLIBC_2.2.5")
HAPTICFMU_OLD(pow, "GLIBC_2.2.5")
HAPTICFMU_OLD(expf, "GLIBC_2.2.5")
HAPTICFMU_OLD(exp2f, "GLIBC_2.2.5")
HAPTICFMU_OLD(logf, "GLIBC_2.2.5")
HAPTICFMU_OLD(log2f, "GLIBC_2.2.5")
HAPTICFMU_OLD(powf, "GLIBC_2.2.5")

/* glibc 2.38+ headers redirect strtol and scanf to C23 versions (which also read 0b101)
 * under _GNU_SOURCE or -std=c23: back to the C99 ones, whose versions are old */
HAPTICFMU_BIND(__isoc23_strtol, strtol, "GLIBC_2.2.5")
HAPTICFMU_BIND(__isoc23_strtoul, strtoul, "GLIBC_2.2.5")
HAPTICFMU_BIND(__isoc23_strtoll, strtoll, "GLIBC_2.2.5")
HAPTICFMU_BIND(__isoc23_strtoull, strtoull, "GLIBC_2.2.5")
HAPTICFMU_BIND(__isoc23_strtoimax, strtoimax, "GLIBC_2.2.5")
HAPTICFMU_BIND(__isoc23_strtoumax, strtoumax, "GLIBC_2.2.5")
HAPTICFMU_BIND(__isoc23_sscanf, __isoc99_sscanf, "GLIBC_2.7")
HAPTICFMU_BIND(__isoc23_fscanf, __isoc99_fscanf, "GLIBC_2.7")
HAPTICFMU_BIND(__isoc23_scanf, __isoc99_scanf, "GLIBC_2.7")
HAPTICFMU_BIND(__isoc23_vsscanf, __isoc99_vsscanf, "GLIBC_2.7")
HAPTICFMU_BIND(__isoc23_vfscanf, __isoc99_vfscanf, "GLIBC_2.7")
HAPTICFMU_BIND(__isoc23_vscanf, __isoc99_vscanf, "GLIBC_2.7")

#undef HAPTICFMU_OLD
#undef HAPTICFMU_BIND
#endif
#endif
#endif
