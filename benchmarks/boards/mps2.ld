/* mps2.ld: memory of QEMU's mps2-an386 (Cortex-M4F) and mps2-an500 (Cortex-M7) boards as the
 * driver of tests/backends/c/test_embedded.py uses it: code and constants from address 0 (ZBT
 * SSRAM1, where the core fetches its vector table at reset), data, bss, heap and the stack in
 * SSRAM2/3 at 0x20000000. */
MEMORY
{
    CODE (rx) : ORIGIN = 0x00000000, LENGTH = 4M
    RAM (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

ENTRY(reset_handler)

SECTIONS
{
    .text : {
        KEEP(*(.vectors))
        *(.text*)
        *(.rodata*)
        KEEP(*(.init)) KEEP(*(.fini))
        . = ALIGN(8);
    } > CODE
    .ARM.exidx : { *(.ARM.exidx*) } > CODE
    .data : {
        __data_start = .;
        *(.data*)
        . = ALIGN(8);
        __data_end = .;
    } > RAM AT > CODE
    __data_load = LOADADDR(.data);
    .bss (NOLOAD) : {
        __bss_start__ = .;
        *(.bss*) *(COMMON)
        . = ALIGN(8);
        __bss_end__ = .;
    } > RAM
    end = .; /* newlib's heap starts here (sbrk) and grows towards the stack */
    __end__ = .;
    __stack_top = ORIGIN(RAM) + LENGTH(RAM);
}
