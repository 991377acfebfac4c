# The C sources of libtwr: the one list read by csrc/Makefile, web/Makefile, the cffi build
# (tools/libtwr_cffi.py) and the Python package (twr.csources: export-c and the benchmark).
# Names are relative to csrc/src. Plain `NAME := a.c b.c` lines only (Python parses them).

# Core: no threads, no allocation, no I/O; builds for the host, WebAssembly and bare metal.
TWR_CORE_SRCS := params.c status.c lfb.c lqr.c controller.c dynamics.c rollout_common.c rollout.c rollout_fast.c reaction.c sensed.c rollout_sensed.c rollout_sensed_lanes.c
# Host only: twr_rollout_parallel() and twr_rollout_threads() over POSIX threads.
TWR_THREAD_SRCS := rollout_threads.c
# Internal headers of csrc/src.
TWR_INTERNAL_HDRS := twr_internal.h rollout_internal.h reaction_internal.h sensed_internal.h
# What an exported controller needs (twr export-c): the laws, without plant or rollouts.
TWR_CONTROLLER_SRCS := params.c status.c lfb.c lqr.c twr_internal.h
# What the reaction plant's LFB law adds to an export (its file holds that plant's dynamics
# too, whose RK4 step is in dynamics.c).
TWR_REACTION_CONTROLLER_SRCS := reaction.c dynamics.c reaction_internal.h
