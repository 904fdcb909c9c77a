# Makefile for the generated 'puma560' controller (hinfgen 0.1.0).
#   make                the static library: controller, quintic reference, real-time step
#   make sil            build and run the host SIL program (puma560_sil; options in SIL_ARGS="...")
#   make ds1103-check   compile the DS1103 files on this host against ds1103_rtlib_decl.h
CC      ?= cc
CFLAGS  ?= -O2 -std=c89 -Wall -Wextra -Werror -pedantic
AR      ?= ar
SIL_ARGS ?=

LIB_OBJS = puma560_hinf.o puma560_traj.o puma560_rt.o

libpuma560_hinf.a: $(LIB_OBJS)
	$(AR) rcs $@ $(LIB_OBJS)

puma560_hinf.o: puma560_hinf.c puma560_hinf.h
	$(CC) $(CFLAGS) -c puma560_hinf.c -o $@

puma560_traj.o: puma560_traj.c puma560_traj.h puma560_hinf.h
	$(CC) $(CFLAGS) -c puma560_traj.c -o $@

puma560_rt.o: puma560_rt.c puma560_rt.h puma560_board.h puma560_traj.h puma560_hinf.h
	$(CC) $(CFLAGS) -c puma560_rt.c -o $@

puma560_board_sil.o: puma560_board_sil.c puma560_board_sil.h puma560_board.h puma560_hinf.h
	$(CC) $(CFLAGS) -c puma560_board_sil.c -o $@

puma560_sil_main.o: puma560_sil_main.c puma560_board_sil.h puma560_board.h puma560_rt.h puma560_traj.h puma560_hinf.h
	$(CC) $(CFLAGS) -c puma560_sil_main.c -o $@

puma560_sil: puma560_sil_main.o puma560_board_sil.o libpuma560_hinf.a
	$(CC) $(CFLAGS) -o $@ puma560_sil_main.o puma560_board_sil.o libpuma560_hinf.a -lm

sil: puma560_sil
	./puma560_sil $(SIL_ARGS)

DS1103_DEPS = ds1103_rtlib_decl.h puma560_board.h puma560_rt.h puma560_traj.h puma560_hinf.h

ds1103-check: puma560_board_ds1103.c puma560_ds1103_main.c $(DS1103_DEPS)
	$(CC) $(CFLAGS) -DHINFGEN_HOST_CHECK -c puma560_board_ds1103.c -o puma560_board_ds1103.check.o
	$(CC) $(CFLAGS) -DHINFGEN_HOST_CHECK -c puma560_ds1103_main.c -o puma560_ds1103_main.check.o
	@echo "ds1103-check: puma560_board_ds1103.c and puma560_ds1103_main.c compile against the RTLib declarations"

clean:
	rm -f *.o libpuma560_hinf.a puma560_sil puma560_sil.csv

.PHONY: clean sil ds1103-check
