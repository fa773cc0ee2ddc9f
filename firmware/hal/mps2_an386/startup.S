/* Reset and exception entry of the MPS2 AN386 board (Cortex-M4F).
 *
 * In assembly so that the FPU is on before any compiled code runs: with -mfloat-abi=hard the
 * compiler may use the FPU registers anywhere (copies, spills), and an FPU instruction while
 * CPACR still denies access is a UsageFault (NOCP).
 *
 * Reset_Handler: FPU on, .data copied from its load image, .bss zeroed, the C++ constructors
 * of static objects run (.init_array), then main(). The symbols come from mps2_an386.ld.
 */
    .syntax unified
    .cpu cortex-m4
    .fpu fpv4-sp-d16
    .thumb

/* The vector table, at address 0 (the reset value of VTOR): the initial stack pointer, the 15
 * system exceptions and the 32 interrupts QEMU's AN386 has. Nothing uses interrupts: the link
 * and the timer are polled, so every entry but reset leads to Default_Handler. */
    .section .vectors, "a", %progbits
    .align 2
    .global doggy_vectors
doggy_vectors:
    .word __stack_top
    .word Reset_Handler
    .word NMI_Handler
    .word HardFault_Handler
    .word MemManage_Handler
    .word BusFault_Handler
    .word UsageFault_Handler
    .word 0, 0, 0, 0
    .word SVC_Handler
    .word DebugMon_Handler
    .word 0
    .word PendSV_Handler
    .word SysTick_Handler
    .rept 32
    .word Default_Handler
    .endr
    .size doggy_vectors, . - doggy_vectors

    .section .text.Reset_Handler, "ax", %progbits
    .align 2
    .global Reset_Handler
    .type Reset_Handler, %function
    .thumb_func
Reset_Handler:
    /* CPACR (0xE000ED88): full access to coprocessors 10 and 11, the FPU. */
    ldr   r0, =0xE000ED88
    ldr   r1, [r0]
    orr   r1, r1, #(0xF << 20)
    str   r1, [r0]
    dsb
    isb

    /* .data: copy the initial values from their load address (in the code RAM). */
    ldr   r0, =__data_start
    ldr   r1, =__data_end
    ldr   r2, =__data_load
1:  cmp   r0, r1
    bhs   2f
    ldr   r3, [r2], #4
    str   r3, [r0], #4
    b     1b

    /* .bss: zero. */
2:  ldr   r0, =__bss_start
    ldr   r1, =__bss_end
    movs  r3, #0
3:  cmp   r0, r1
    bhs   4f
    str   r3, [r0], #4
    b     3b

    /* Constructors of static objects (none of which may allocate: check-firmware-elf.sh). */
4:  ldr   r4, =__init_array_start
    ldr   r5, =__init_array_end
5:  cmp   r4, r5
    bhs   6f
    ldr   r3, [r4], #4
    blx   r3
    b     5b

6:  bl    main
    /* main never returns; if it did, stop here rather than run off into whatever follows. */
7:  b     7b
    .pool
    .size Reset_Handler, . - Reset_Handler

/* An unexpected exception stops the core in a loop: the PC link falls silent, the host times
 * out and reports it (`-d int,guest_errors` on QEMU's command line shows which one it was). */
    .section .text.Default_Handler, "ax", %progbits
    .align 2
    .global Default_Handler
    .type Default_Handler, %function
    .thumb_func
Default_Handler:
    b     Default_Handler
    .size Default_Handler, . - Default_Handler

    .weak NMI_Handler
    .thumb_set NMI_Handler, Default_Handler
    .weak HardFault_Handler
    .thumb_set HardFault_Handler, Default_Handler
    .weak MemManage_Handler
    .thumb_set MemManage_Handler, Default_Handler
    .weak BusFault_Handler
    .thumb_set BusFault_Handler, Default_Handler
    .weak UsageFault_Handler
    .thumb_set UsageFault_Handler, Default_Handler
    .weak SVC_Handler
    .thumb_set SVC_Handler, Default_Handler
    .weak DebugMon_Handler
    .thumb_set DebugMon_Handler, Default_Handler
    .weak PendSV_Handler
    .thumb_set PendSV_Handler, Default_Handler
    .weak SysTick_Handler
    .thumb_set SysTick_Handler, Default_Handler

/* The instruction timer's calibration loop (board.hpp): for iterations n ≥ 1 it executes n
 * times `subs` and `bne` and once `bx`, exactly 2n + 1 instructions. */
    .section .text.doggyCalibrationLoop, "ax", %progbits
    .align 2
    .global doggyCalibrationLoop
    .type doggyCalibrationLoop, %function
    .thumb_func
doggyCalibrationLoop:
    subs  r0, r0, #1
    bne   doggyCalibrationLoop
    bx    lr
    .size doggyCalibrationLoop, . - doggyCalibrationLoop
