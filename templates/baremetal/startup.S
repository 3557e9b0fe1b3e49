/*
 * startup.S - vector table and reset handler of the bare-metal test image.
 *
 * Hand-written, shared by every Cortex-M part (ARMv6-M, ARMv7-M, ARMv7E-M):
 * only Thumb instructions that exist on ARMv6-M are used.
 *
 * Reset_Handler, in this order:
 *   1. loads the stack pointer from the linker symbol __stack_top (the core
 *      already did so from vector 0; a debugger that jumps to the reset
 *      handler does not);
 *   2. on parts with an FPU (__ARM_FP defined by the compiler), grants full
 *      access to CP10 and CP11 in CPACR and synchronizes (DSB, ISB), before any
 *      floating-point instruction can run;
 *   3. copies .data from its load address in flash to RAM and zeroes .bss;
 *   4. calls main() and passes its return value to _exit() (newlib's rdimon:
 *      semihosting SYS_EXIT, so QEMU ends with that status).
 *
 * Every fault and unexpected exception lands in Fault_Handler, which prints
 * "fault: exception N at pc 0x..." through semihosting (SYS_WRITE0) and stops
 * the emulator with a run-time error (SYS_EXIT, ADP_Stopped_RunTimeErrorUnknown),
 * so that a crash ends the run at once instead of waiting for a timeout.
 *
 * trace_null_step is the empty step used to measure the driver's overhead:
 * exactly one instruction (bx lr).
 */

    .syntax unified
    .thumb

/* ---------------------------------------------------------------- vectors */
    .section .isr_vector, "a", %progbits
    .align 2
    .globl __isr_vector
__isr_vector:
    .word __stack_top           /*  0: initial main stack pointer */
    .word Reset_Handler         /*  1: reset */
    .word Fault_Handler         /*  2: NMI */
    .word Fault_Handler         /*  3: HardFault */
    .word Fault_Handler         /*  4: MemManage (ARMv7-M) */
    .word Fault_Handler         /*  5: BusFault (ARMv7-M) */
    .word Fault_Handler         /*  6: UsageFault (ARMv7-M) */
    .word 0, 0, 0, 0            /*  7-10: reserved */
    .word Fault_Handler         /* 11: SVCall */
    .word Fault_Handler         /* 12: DebugMonitor (ARMv7-M) */
    .word 0                     /* 13: reserved */
    .word Fault_Handler         /* 14: PendSV */
    .word Fault_Handler         /* 15: SysTick (never enabled) */
    .rept 32                    /* 16-47: external interrupts (never enabled) */
    .word Fault_Handler
    .endr
    .size __isr_vector, . - __isr_vector

/* ---------------------------------------------------------- reset handler */
    .text
    .align 2
    .thumb_func
    .globl Reset_Handler
    .type Reset_Handler, %function
Reset_Handler:
    ldr r0, =__stack_top
    mov sp, r0

#if defined(__ARM_FP)
    /* CPACR (0xE000ED88): CP10 and CP11 full access, bits 20-23. */
    ldr r0, =0xE000ED88
    ldr r1, [r0]
    ldr r2, =0x00F00000
    orrs r1, r1, r2
    str r1, [r0]
    dsb
    isb
#endif

    /* .data: copy [__data_load, ...) to [__data_start, __data_end). */
    ldr r0, =__data_load
    ldr r1, =__data_start
    ldr r2, =__data_end
1:  cmp r1, r2
    bhs 2f
    ldr r3, [r0]
    str r3, [r1]
    adds r0, r0, #4
    adds r1, r1, #4
    b 1b
2:
    /* .bss: zero [__bss_start, __bss_end). */
    ldr r1, =__bss_start
    ldr r2, =__bss_end
    movs r3, #0
3:  cmp r1, r2
    bhs 4f
    str r3, [r1]
    adds r1, r1, #4
    b 3b
4:
    bl main
    bl _exit
5:  b 5b
    .size Reset_Handler, . - Reset_Handler
    .ltorg

/* ---------------------------------------------------------- fault handler */
    .align 2
    .thumb_func
    .globl Fault_Handler
    .type Fault_Handler, %function
Fault_Handler:
    /* r4 = exception number (IPSR), r5 = stacked pc of the faulting code. */
    mrs r4, ipsr
    mov r0, lr
    movs r1, #4
    tst r0, r1
    beq 1f
    mrs r0, psp
    b 2f
1:  mrs r0, msp
2:  ldr r5, [r0, #24]
    ldr r0, =__fault_text
    movs r1, r4
    bl __fault_put_hex
    ldr r0, =__fault_text_pc
    movs r1, r5
    bl __fault_put_hex
    movs r0, #0x04              /* SYS_WRITE0 */
    ldr r1, =__fault_message
    bkpt 0xab
    movs r0, #0x18              /* SYS_EXIT */
    ldr r1, =0x20023            /* ADP_Stopped_RunTimeErrorUnknown */
    bkpt 0xab
3:  b 3b
    .size Fault_Handler, . - Fault_Handler

/* Write r1 as 8 hexadecimal digits at r0 (clobbers r1-r3). */
    .thumb_func
    .type __fault_put_hex, %function
__fault_put_hex:
    movs r3, #8
1:  subs r3, r3, #1
    movs r2, #15
    ands r2, r2, r1
    cmp r2, #10
    blo 2f
    adds r2, r2, #('a' - '0' - 10)
2:  adds r2, r2, #'0'
    strb r2, [r0, r3]
    lsrs r1, r1, #4
    cmp r3, #0
    bne 1b
    bx lr
    .size __fault_put_hex, . - __fault_put_hex
    .ltorg

/* ---------------------------------------------------- empty step (1 insn) */
    .align 2
    .thumb_func
    .globl trace_null_step
    .type trace_null_step, %function
trace_null_step:
    bx lr
    .size trace_null_step, . - trace_null_step

/* Fault message, in RAM (.data) so that the handler can write the digits. */
    .data
__fault_message:
    .ascii "fault: exception 0x"
__fault_text:
    .ascii "00000000 at pc 0x"
__fault_text_pc:
    .ascii "00000000\n"
    .byte 0
    .align 2
