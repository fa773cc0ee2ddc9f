@ The Kalman filter's measurement update of one scalar component (thesis eq. (4.12)-(4.14)) on the
@ Cortex-M4F, for KalmanFilter::updateScalar (estimator.cpp), which holds the same computation in
@ C++ for the host:
@
@   K_i = (Σhᵀ)_i / s                     eq. (4.12), with inverse = 1/s
@   x_i += K_i ν                           eq. (4.13), ν the innovation
@   Σ_ij −= K_i (Σhᵀ)_j   for j ≥ i        eq. (4.14), the upper triangle only (136 entries)
@
@ in the same order and rounding as the C++ (one multiply for K_i, fused multiply-add for x_i and
@ fused multiply-subtract for Σ_ij, as GCC contracts the C++ on this target).
@
@ Why assembly: the update is nine passes over 136 entries a sample, and GCC loads and stores
@ each entry with its own VLDR/VSTR (three instructions an entry with the multiply). Here Σhᵀ
@ stays in s16-s31 for the whole update and each row of the triangle moves with one VLDM and one
@ VSTM (two for the four longest rows), so an entry costs one VFMS and the update about 260
@ instructions instead of about 600 (measured by test_m4_bench, docs/firmware.md).
@
@ void doggy_fw_kalman_rank1_update(float* sigma,        r0: Σ, 16 x 16 row-major (64-byte rows)
@                                   float* x,            r1: the state, 16
@                                   const float* sigma_h, r2: Σhᵀ, 16 (not inside Σ or x)
@                                   float inverse,       s0: 1/s
@                                   float innovation);   s1: ν
@ AAPCS (hard float): s16-s31 are callee-saved, hence the VPUSH/VPOP (64 bytes of stack).
@ Registers: s2 = K_i, s3 = x_i, s4-s15 = up to 12 entries of a row, r3 = the row's address.

    .syntax unified
    .thumb
    .fpu fpv4-sp-d16
    .text
    .section .text.doggy_fw_kalman_rank1_update,"ax",%progbits
    .global doggy_fw_kalman_rank1_update
    .type doggy_fw_kalman_rank1_update, %function
    .align 2
doggy_fw_kalman_rank1_update:
    vpush {s16-s31}
    vldmia r2, {s16-s31}               @ Σhᵀ
    @ row 0: columns 0..15
    vmul.f32 s2, s16, s0
    vldr s3, [r1, #0]
    vfma.f32 s3, s2, s1
    vstr s3, [r1, #0]
    mov r3, r0
    vldmia r3, {s4-s11}
    vfms.f32 s4, s2, s16
    vfms.f32 s5, s2, s17
    vfms.f32 s6, s2, s18
    vfms.f32 s7, s2, s19
    vfms.f32 s8, s2, s20
    vfms.f32 s9, s2, s21
    vfms.f32 s10, s2, s22
    vfms.f32 s11, s2, s23
    vstmia r3!, {s4-s11}
    vldmia r3, {s4-s11}
    vfms.f32 s4, s2, s24
    vfms.f32 s5, s2, s25
    vfms.f32 s6, s2, s26
    vfms.f32 s7, s2, s27
    vfms.f32 s8, s2, s28
    vfms.f32 s9, s2, s29
    vfms.f32 s10, s2, s30
    vfms.f32 s11, s2, s31
    vstmia r3, {s4-s11}
    @ row 1: columns 1..15
    vmul.f32 s2, s17, s0
    vldr s3, [r1, #4]
    vfma.f32 s3, s2, s1
    vstr s3, [r1, #4]
    add r3, r0, #68
    vldmia r3, {s4-s11}
    vfms.f32 s4, s2, s17
    vfms.f32 s5, s2, s18
    vfms.f32 s6, s2, s19
    vfms.f32 s7, s2, s20
    vfms.f32 s8, s2, s21
    vfms.f32 s9, s2, s22
    vfms.f32 s10, s2, s23
    vfms.f32 s11, s2, s24
    vstmia r3!, {s4-s11}
    vldmia r3, {s4-s10}
    vfms.f32 s4, s2, s25
    vfms.f32 s5, s2, s26
    vfms.f32 s6, s2, s27
    vfms.f32 s7, s2, s28
    vfms.f32 s8, s2, s29
    vfms.f32 s9, s2, s30
    vfms.f32 s10, s2, s31
    vstmia r3, {s4-s10}
    @ row 2: columns 2..15
    vmul.f32 s2, s18, s0
    vldr s3, [r1, #8]
    vfma.f32 s3, s2, s1
    vstr s3, [r1, #8]
    add r3, r0, #136
    vldmia r3, {s4-s10}
    vfms.f32 s4, s2, s18
    vfms.f32 s5, s2, s19
    vfms.f32 s6, s2, s20
    vfms.f32 s7, s2, s21
    vfms.f32 s8, s2, s22
    vfms.f32 s9, s2, s23
    vfms.f32 s10, s2, s24
    vstmia r3!, {s4-s10}
    vldmia r3, {s4-s10}
    vfms.f32 s4, s2, s25
    vfms.f32 s5, s2, s26
    vfms.f32 s6, s2, s27
    vfms.f32 s7, s2, s28
    vfms.f32 s8, s2, s29
    vfms.f32 s9, s2, s30
    vfms.f32 s10, s2, s31
    vstmia r3, {s4-s10}
    @ row 3: columns 3..15
    vmul.f32 s2, s19, s0
    vldr s3, [r1, #12]
    vfma.f32 s3, s2, s1
    vstr s3, [r1, #12]
    add r3, r0, #204
    vldmia r3, {s4-s10}
    vfms.f32 s4, s2, s19
    vfms.f32 s5, s2, s20
    vfms.f32 s6, s2, s21
    vfms.f32 s7, s2, s22
    vfms.f32 s8, s2, s23
    vfms.f32 s9, s2, s24
    vfms.f32 s10, s2, s25
    vstmia r3!, {s4-s10}
    vldmia r3, {s4-s9}
    vfms.f32 s4, s2, s26
    vfms.f32 s5, s2, s27
    vfms.f32 s6, s2, s28
    vfms.f32 s7, s2, s29
    vfms.f32 s8, s2, s30
    vfms.f32 s9, s2, s31
    vstmia r3, {s4-s9}
    @ row 4: columns 4..15
    vmul.f32 s2, s20, s0
    vldr s3, [r1, #16]
    vfma.f32 s3, s2, s1
    vstr s3, [r1, #16]
    add r3, r0, #272
    vldmia r3, {s4-s15}
    vfms.f32 s4, s2, s20
    vfms.f32 s5, s2, s21
    vfms.f32 s6, s2, s22
    vfms.f32 s7, s2, s23
    vfms.f32 s8, s2, s24
    vfms.f32 s9, s2, s25
    vfms.f32 s10, s2, s26
    vfms.f32 s11, s2, s27
    vfms.f32 s12, s2, s28
    vfms.f32 s13, s2, s29
    vfms.f32 s14, s2, s30
    vfms.f32 s15, s2, s31
    vstmia r3, {s4-s15}
    @ row 5: columns 5..15
    vmul.f32 s2, s21, s0
    vldr s3, [r1, #20]
    vfma.f32 s3, s2, s1
    vstr s3, [r1, #20]
    add r3, r0, #340
    vldmia r3, {s4-s14}
    vfms.f32 s4, s2, s21
    vfms.f32 s5, s2, s22
    vfms.f32 s6, s2, s23
    vfms.f32 s7, s2, s24
    vfms.f32 s8, s2, s25
    vfms.f32 s9, s2, s26
    vfms.f32 s10, s2, s27
    vfms.f32 s11, s2, s28
    vfms.f32 s12, s2, s29
    vfms.f32 s13, s2, s30
    vfms.f32 s14, s2, s31
    vstmia r3, {s4-s14}
    @ row 6: columns 6..15
    vmul.f32 s2, s22, s0
    vldr s3, [r1, #24]
    vfma.f32 s3, s2, s1
    vstr s3, [r1, #24]
    add r3, r0, #408
    vldmia r3, {s4-s13}
    vfms.f32 s4, s2, s22
    vfms.f32 s5, s2, s23
    vfms.f32 s6, s2, s24
    vfms.f32 s7, s2, s25
    vfms.f32 s8, s2, s26
    vfms.f32 s9, s2, s27
    vfms.f32 s10, s2, s28
    vfms.f32 s11, s2, s29
    vfms.f32 s12, s2, s30
    vfms.f32 s13, s2, s31
    vstmia r3, {s4-s13}
    @ row 7: columns 7..15
    vmul.f32 s2, s23, s0
    vldr s3, [r1, #28]
    vfma.f32 s3, s2, s1
    vstr s3, [r1, #28]
    add r3, r0, #476
    vldmia r3, {s4-s12}
    vfms.f32 s4, s2, s23
    vfms.f32 s5, s2, s24
    vfms.f32 s6, s2, s25
    vfms.f32 s7, s2, s26
    vfms.f32 s8, s2, s27
    vfms.f32 s9, s2, s28
    vfms.f32 s10, s2, s29
    vfms.f32 s11, s2, s30
    vfms.f32 s12, s2, s31
    vstmia r3, {s4-s12}
    @ row 8: columns 8..15
    vmul.f32 s2, s24, s0
    vldr s3, [r1, #32]
    vfma.f32 s3, s2, s1
    vstr s3, [r1, #32]
    add r3, r0, #544
    vldmia r3, {s4-s11}
    vfms.f32 s4, s2, s24
    vfms.f32 s5, s2, s25
    vfms.f32 s6, s2, s26
    vfms.f32 s7, s2, s27
    vfms.f32 s8, s2, s28
    vfms.f32 s9, s2, s29
    vfms.f32 s10, s2, s30
    vfms.f32 s11, s2, s31
    vstmia r3, {s4-s11}
    @ row 9: columns 9..15
    vmul.f32 s2, s25, s0
    vldr s3, [r1, #36]
    vfma.f32 s3, s2, s1
    vstr s3, [r1, #36]
    add r3, r0, #612
    vldmia r3, {s4-s10}
    vfms.f32 s4, s2, s25
    vfms.f32 s5, s2, s26
    vfms.f32 s6, s2, s27
    vfms.f32 s7, s2, s28
    vfms.f32 s8, s2, s29
    vfms.f32 s9, s2, s30
    vfms.f32 s10, s2, s31
    vstmia r3, {s4-s10}
    @ row 10: columns 10..15
    vmul.f32 s2, s26, s0
    vldr s3, [r1, #40]
    vfma.f32 s3, s2, s1
    vstr s3, [r1, #40]
    add r3, r0, #680
    vldmia r3, {s4-s9}
    vfms.f32 s4, s2, s26
    vfms.f32 s5, s2, s27
    vfms.f32 s6, s2, s28
    vfms.f32 s7, s2, s29
    vfms.f32 s8, s2, s30
    vfms.f32 s9, s2, s31
    vstmia r3, {s4-s9}
    @ row 11: columns 11..15
    vmul.f32 s2, s27, s0
    vldr s3, [r1, #44]
    vfma.f32 s3, s2, s1
    vstr s3, [r1, #44]
    add r3, r0, #748
    vldmia r3, {s4-s8}
    vfms.f32 s4, s2, s27
    vfms.f32 s5, s2, s28
    vfms.f32 s6, s2, s29
    vfms.f32 s7, s2, s30
    vfms.f32 s8, s2, s31
    vstmia r3, {s4-s8}
    @ row 12: columns 12..15
    vmul.f32 s2, s28, s0
    vldr s3, [r1, #48]
    vfma.f32 s3, s2, s1
    vstr s3, [r1, #48]
    add r3, r0, #816
    vldmia r3, {s4-s7}
    vfms.f32 s4, s2, s28
    vfms.f32 s5, s2, s29
    vfms.f32 s6, s2, s30
    vfms.f32 s7, s2, s31
    vstmia r3, {s4-s7}
    @ row 13: columns 13..15
    vmul.f32 s2, s29, s0
    vldr s3, [r1, #52]
    vfma.f32 s3, s2, s1
    vstr s3, [r1, #52]
    add r3, r0, #884
    vldmia r3, {s4-s6}
    vfms.f32 s4, s2, s29
    vfms.f32 s5, s2, s30
    vfms.f32 s6, s2, s31
    vstmia r3, {s4-s6}
    @ row 14: columns 14..15
    vmul.f32 s2, s30, s0
    vldr s3, [r1, #56]
    vfma.f32 s3, s2, s1
    vstr s3, [r1, #56]
    add r3, r0, #952
    vldmia r3, {s4-s5}
    vfms.f32 s4, s2, s30
    vfms.f32 s5, s2, s31
    vstmia r3, {s4-s5}
    @ row 15: columns 15..15
    vmul.f32 s2, s31, s0
    vldr s3, [r1, #60]
    vfma.f32 s3, s2, s1
    vstr s3, [r1, #60]
    add r3, r0, #1020
    vldmia r3, {s4}
    vfms.f32 s4, s2, s31
    vstmia r3, {s4}
    vpop {s16-s31}
    bx lr
    .size doggy_fw_kalman_rank1_update, .-doggy_fw_kalman_rank1_update
