# Makefile for the generated 'rm10' controller (hinfgen 0.1.0).
#   make                the static library: controller, quintic reference, real-time step
#   make sil            build and run the host SIL program (rm10_sil; options in SIL_ARGS="...")
#   make ds1103-check   compile the DS1103 files on this host against ds1103_rtlib_decl.h
CC      ?= cc
CFLAGS  ?= -O2 -std=c89 -Wall -Wextra -Werror -pedantic
AR      ?= ar
SIL_ARGS ?=

LIB_OBJS = rm10_hinf.o rm10_traj.o rm10_rt.o

librm10_hinf.a: $(LIB_OBJS)
	$(AR) rcs $@ $(LIB_OBJS)

rm10_hinf.o: rm10_hinf.c rm10_hinf.h
	$(CC) $(CFLAGS) -c rm10_hinf.c -o $@

rm10_traj.o: rm10_traj.c rm10_traj.h rm10_hinf.h
	$(CC) $(CFLAGS) -c rm10_traj.c -o $@

rm10_rt.o: rm10_rt.c rm10_rt.h rm10_board.h rm10_traj.h rm10_hinf.h
	$(CC) $(CFLAGS) -c rm10_rt.c -o $@

rm10_board_sil.o: rm10_board_sil.c rm10_board_sil.h rm10_board.h rm10_hinf.h
	$(CC) $(CFLAGS) -c rm10_board_sil.c -o $@

rm10_sil_main.o: rm10_sil_main.c rm10_board_sil.h rm10_board.h rm10_rt.h rm10_traj.h rm10_hinf.h
	$(CC) $(CFLAGS) -c rm10_sil_main.c -o $@

rm10_sil: rm10_sil_main.o rm10_board_sil.o librm10_hinf.a
	$(CC) $(CFLAGS) -o $@ rm10_sil_main.o rm10_board_sil.o librm10_hinf.a -lm

sil: rm10_sil
	./rm10_sil $(SIL_ARGS)

DS1103_DEPS = ds1103_rtlib_decl.h rm10_board.h rm10_rt.h rm10_traj.h rm10_hinf.h

ds1103-check: rm10_board_ds1103.c rm10_ds1103_main.c $(DS1103_DEPS)
	$(CC) $(CFLAGS) -DHINFGEN_HOST_CHECK -c rm10_board_ds1103.c -o rm10_board_ds1103.check.o
	$(CC) $(CFLAGS) -DHINFGEN_HOST_CHECK -c rm10_ds1103_main.c -o rm10_ds1103_main.check.o
	@echo "ds1103-check: rm10_board_ds1103.c and rm10_ds1103_main.c compile against the RTLib declarations"

clean:
	rm -f *.o librm10_hinf.a rm10_sil rm10_sil.csv

.PHONY: clean sil ds1103-check
