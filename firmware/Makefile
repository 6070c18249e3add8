# The crawler firmware for an ATmega328P at 16 MHz (Arduino Uno / Nano), built with Debian's
# gcc-avr and avr-libc:  make            -> build/crawler.elf and build/crawler.hex
#                        make flash PORT=/dev/ttyACM0   (avrdude through the Arduino bootloader)
# Timing can be changed on the command line (see src/config.h), e.g. make MOVE_FRAMES=8;
# the tests build with short moves into their own folder: make BUILD=/tmp/x FRAME_US=10000 ...

MCU = atmega328p
F_CPU = 16000000UL
BUILD ?= build
FRAME_US ?= 20000
MOVE_FRAMES ?= 5
SETTLE_FRAMES ?= 2
PORT ?= /dev/ttyACM0
PROGRAMMER ?= arduino
UPLOAD_BAUD ?= 115200

CC = avr-gcc
OBJCOPY = avr-objcopy
CFLAGS = -mmcu=$(MCU) -DF_CPU=$(F_CPU) -DFRAME_US=$(FRAME_US)UL -DMOVE_FRAMES=$(MOVE_FRAMES) -DSETTLE_FRAMES=$(SETTLE_FRAMES) \
         -std=gnu11 -Os -g -Wall -Wextra -ffunction-sections -fdata-sections $(EXTRA_CFLAGS)
LDFLAGS = -mmcu=$(MCU) -Wl,--gc-sections

SOURCES = $(wildcard src/*.c)
OBJECTS = $(patsubst src/%.c,$(BUILD)/%.o,$(SOURCES))

all: $(BUILD)/crawler.hex

$(BUILD)/%.o: src/%.c src/*.h Makefile | $(BUILD)
	$(CC) $(CFLAGS) -c $< -o $@

$(BUILD)/crawler.elf: $(OBJECTS)
	$(CC) $(LDFLAGS) $^ -o $@

$(BUILD)/crawler.hex: $(BUILD)/crawler.elf
	$(OBJCOPY) -O ihex -R .eeprom $< $@

$(BUILD):
	mkdir -p $@

flash: $(BUILD)/crawler.hex
	avrdude -p $(MCU) -c $(PROGRAMMER) -P $(PORT) -b $(UPLOAD_BAUD) -U flash:w:$<:i

# The simulator harness (a program for this computer, not for the AVR): see sim/crawler_sim.c.
HOST_CC ?= gcc
SIMAVR_INCLUDE ?= /usr/include/simavr

sim: $(BUILD)/crawler_sim $(BUILD)/parse_stream

$(BUILD)/crawler_sim: sim/crawler_sim.c Makefile | $(BUILD)
	$(HOST_CC) -O2 -std=gnu11 -Wall -Wextra -I$(SIMAVR_INCLUDE) -I$(SIMAVR_INCLUDE)/parts $< -o $@ \
	  -lsimavr -lsimavrparts -lelf -lpthread -lm

# The firmware's frame parser compiled for this computer (the tests compare it with crawlerlib's).
$(BUILD)/parse_stream: sim/parse_stream.c src/protocol.c src/crc8.c src/protocol.h src/crc8.h Makefile | $(BUILD)
	$(HOST_CC) -O2 -std=gnu11 -Wall -Wextra sim/parse_stream.c src/protocol.c src/crc8.c -o $@

clean:
	rm -rf $(BUILD)

.PHONY: all sim flash clean
