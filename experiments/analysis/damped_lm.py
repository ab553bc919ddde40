"""MINPACK's Levenberg-Marquardt ``lmder``, compiled: the refinement of
:mod:`experiments.analysis.damped_modes`, repeatable to the bit.

The fit of damped sinusoids to a decaying transient is ill-conditioned, and amplifies the last
bit of a rounding difference into a different local optimum. MINPACK through
``scipy.optimize.leastsq`` and OpenBLAS/LAPACK (``np.linalg.lstsq``, ``pinv``, ``J^T J``) round
differently with the memory alignment of their work arrays, so the same record gave different
fits, and verdicts, from one call to the next in one process. Here the algebra is written out
as explicit loops compiled by numba (``@njit(cache=True)``, no ``fastmath``, no BLAS or LAPACK
call), whose order of operations does not depend on where the arrays lie
(``tests/experiments/analysis/test_repeatable.py``):

* :func:`model_and_jacobian`: the model of the ``damped_modes`` docstring and its analytic
  Jacobian, stored transposed (one row per parameter: MINPACK's columns, contiguous).
* :func:`lmder`: MINPACK's ``lmder`` (More, Garbow and Hillstrom 1980, *User guide for
  MINPACK-1*, ANL-80-74; the algorithm of More 1978, "The Levenberg-Marquardt algorithm:
  implementation and theory", Lecture Notes in Mathematics 630) transcribed line by line:
  ``qrfac`` (Householder QR with column pivoting), ``lmpar`` (the Levenberg-Marquardt parameter
  of the trust region), ``qrsolv`` (Givens rotations) and ``enorm``, with ``mode=1`` (the
  parameters scaled by the Jacobian's column norms), as ``scipy.optimize.leastsq`` calls it.
  Its sums are :func:`experiments.analysis.dense_algebra.dot`'s (four interleaved partial sums)
  and ``enorm`` is the plain root of that sum where it neither over- nor underflows, so its
  last bits differ from scipy's MINPACK, not its algorithm.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["MAX_EXPONENT", "lmder", "model_and_jacobian"]

MAX_EXPONENT = 60.0     # |sigma tau| beyond which a fitted envelope is held (overflow)
_EPSMCH = 2.220446049250313e-16     # MINPACK's dpmpar(1): the machine precision
_DWARF = 2.2250738585072014e-308    # dpmpar(2): the smallest positive magnitude
_RDWARF = 3.834e-20                 # enorm's constants (MINPACK)
_RGIANT = 1.304e19


@njit(cache=True)
def model_and_jacobian(params, tau, value, jac):
    """Fill ``value`` (m,) with the model at ``params`` and ``jac`` (n, m) with its Jacobian,
    row ``j`` the derivative with respect to ``params[j]``."""
    m = tau.size
    n = params.size
    for i in range(m):
        value[i] = params[0] + params[1] * tau[i]
        jac[0, i] = 1.0
        jac[1, i] = tau[i]
    for j in range(2, n, 4):
        s, w, a, b = params[j], params[j + 1], params[j + 2], params[j + 3]
        for i in range(m):
            e = min(max(s * tau[i], -MAX_EXPONENT), MAX_EXPONENT)
            env = math.exp(e)
            c = env * math.cos(w * tau[i])
            sn = env * math.sin(w * tau[i])
            mode = a * c + b * sn
            value[i] += mode
            jac[j, i] = tau[i] * mode
            jac[j + 1, i] = tau[i] * (b * c - a * sn)
            jac[j + 2, i] = c
            jac[j + 3, i] = sn


@njit(cache=True)
def _dot(a, b, start, stop):
    """:func:`experiments.analysis.dense_algebra.dot`, copied: numba's on-disk cache of a
    function is keyed to its own file only, so a compiled function calling another module's
    would keep a stale copy of it when that module changes.
    ``sum(a[start:stop] * b[start:stop])`` in four interleaved partial sums (``i`` modulo 4
    from ``start``, added as ``(s0 + s1) + (s2 + s3)`` and then the remainder in order): a fixed
    order of operations, four times the speed of one running sum."""
    s0 = s1 = s2 = s3 = 0.0
    i = start
    while i + 4 <= stop:
        s0 += a[i] * b[i]
        s1 += a[i + 1] * b[i + 1]
        s2 += a[i + 2] * b[i + 2]
        s3 += a[i + 3] * b[i + 3]
        i += 4
    total = (s0 + s1) + (s2 + s3)
    while i < stop:
        total += a[i] * b[i]
        i += 1
    return total



@njit(cache=True)
def _enorm(x, start, stop):
    """MINPACK's ``enorm``: the Euclidean norm of ``x[start:stop]`` without over- or
    underflow; the plain sum of squares (:func:`_dot`) where it neither over- nor underflows."""
    plain = _dot(x, x, start, stop)
    if 1e-290 < plain < 1e290:
        return math.sqrt(plain)
    s1 = s2 = s3 = 0.0
    x1max = x3max = 0.0
    agiant = _RGIANT / float(max(stop - start, 1))
    for i in range(start, stop):
        xabs = abs(x[i])
        if _RDWARF < xabs < agiant:
            s2 += xabs * xabs
        elif xabs <= _RDWARF:
            if xabs > x3max:
                s3 = 1.0 + s3 * (x3max / xabs) ** 2
                x3max = xabs
            elif xabs != 0.0:
                s3 += (xabs / x3max) ** 2
        else:
            if xabs > x1max:
                s1 = 1.0 + s1 * (x1max / xabs) ** 2
                x1max = xabs
            else:
                s1 += (xabs / x1max) ** 2
    if s1 != 0.0:
        return x1max * math.sqrt(s1 + (s2 / x1max) / x1max)
    if s2 != 0.0:
        if s2 >= x3max:
            return math.sqrt(s2 * (1.0 + (x3max / s2) * (x3max * s3)))
        return math.sqrt(x3max * ((s2 / x3max) + (x3max * s3)))
    return x3max * math.sqrt(s3)


#: columns of a row swept at once by :func:`_column_dots` (a multiple of 4, so that each of
#: :func:`_dot`'s four partial sums meets its elements in the same order)
_BLOCK = 512


@njit(cache=True)
def _column_dots(a, j, m, dots, acc):
    """``dots[k] = _dot(a[j], a[k], j, m)`` for every ``k > j``, bit for bit: each dot's four
    partial sums see the same elements in the same order, but the rows are swept together,
    ``_BLOCK`` columns at a time and two rows a pass, so that ``a[j]``'s block is read from
    the cache (the Householder update is bound by memory, not arithmetic)."""
    n = a.shape[0]
    acc[j + 1:, :] = 0.0
    full = j + ((m - j) // 4) * 4
    i0 = j
    while i0 < full:
        i1 = min(i0 + _BLOCK, full)
        for k in range(j + 1, n, 2):    # two rows a pass (the last one twice when odd)
            k1 = min(k + 1, n - 1)
            s0, s1, s2, s3 = acc[k, 0], acc[k, 1], acc[k, 2], acc[k, 3]
            t0, t1, t2, t3 = acc[k1, 0], acc[k1, 1], acc[k1, 2], acc[k1, 3]
            i = i0
            while i < i1:
                x0, x1, x2, x3 = a[j, i], a[j, i + 1], a[j, i + 2], a[j, i + 3]
                s0 += x0 * a[k, i]
                s1 += x1 * a[k, i + 1]
                s2 += x2 * a[k, i + 2]
                s3 += x3 * a[k, i + 3]
                t0 += x0 * a[k1, i]
                t1 += x1 * a[k1, i + 1]
                t2 += x2 * a[k1, i + 2]
                t3 += x3 * a[k1, i + 3]
                i += 4
            acc[k, 0], acc[k, 1], acc[k, 2], acc[k, 3] = s0, s1, s2, s3
            acc[k1, 0], acc[k1, 1], acc[k1, 2], acc[k1, 3] = t0, t1, t2, t3
        i0 = i1
    for k in range(j + 1, n):
        total = (acc[k, 0] + acc[k, 1]) + (acc[k, 2] + acc[k, 3])
        for i in range(full, m):
            total += a[j, i] * a[k, i]
        dots[k] = total


@njit(cache=True)
def _qrfac(a, ipvt, rdiag, acnorm, wa, dots, acc):
    """MINPACK's ``qrfac`` with pivoting on ``a`` (n columns of m, stored as rows; ``dots``
    (n,) and ``acc`` (n, 4) work arrays), each column's dots computed together first
    (:func:`_column_dots`, the same sums): every element sees MINPACK's operations."""
    n, m = a.shape
    for j in range(n):
        acnorm[j] = _enorm(a[j], 0, m)
        rdiag[j] = acnorm[j]
        wa[j] = rdiag[j]
        ipvt[j] = j
    for j in range(min(m, n)):
        kmax = j
        for k in range(j, n):
            if rdiag[k] > rdiag[kmax]:
                kmax = k
        if kmax != j:
            for i in range(m):
                temp = a[j, i]
                a[j, i] = a[kmax, i]
                a[kmax, i] = temp
            rdiag[kmax] = rdiag[j]
            wa[kmax] = wa[j]
            k = ipvt[j]
            ipvt[j] = ipvt[kmax]
            ipvt[kmax] = k
        ajnorm = _enorm(a[j], j, m)
        if ajnorm != 0.0:
            if a[j, j] < 0.0:
                ajnorm = -ajnorm
            for i in range(j, m):
                a[j, i] /= ajnorm
            a[j, j] += 1.0
            _column_dots(a, j, m, dots, acc)   # a[j] is not changed by the updates below
            for k in range(j + 1, n):
                dots[k] /= a[j, j]
            for k in range(j + 1, n):
                temp = dots[k]
                for i in range(j, m):
                    a[k, i] -= temp * a[j, i]
            for k in range(j + 1, n):
                if rdiag[k] != 0.0:
                    temp = a[k, j] / rdiag[k]
                    rdiag[k] *= math.sqrt(max(0.0, 1.0 - temp * temp))
                    if 0.05 * (rdiag[k] / wa[k]) ** 2 <= _EPSMCH:
                        rdiag[k] = _enorm(a[k], j + 1, m)
                        wa[k] = rdiag[k]
        rdiag[j] = -ajnorm


@njit(cache=True)
def _qrsolv(r, ipvt, diag, qtb, x, sdiag, wa):
    """MINPACK's ``qrsolv``: ``x`` solving ``A x = b, D x = 0`` in the least-squares sense
    from the QR factors of ``A`` (``r[j, i]`` is MINPACK's ``r(i, j)``)."""
    n = diag.size
    for j in range(n):
        for i in range(j, n):
            r[j, i] = r[i, j]
        x[j] = r[j, j]
        wa[j] = qtb[j]
    for j in range(n):
        lj = ipvt[j]
        if diag[lj] != 0.0:
            for k in range(j, n):
                sdiag[k] = 0.0
            sdiag[j] = diag[lj]
            qtbpj = 0.0
            for k in range(j, n):
                if sdiag[k] == 0.0:
                    continue
                if abs(r[k, k]) < abs(sdiag[k]):
                    cotan = r[k, k] / sdiag[k]
                    sin = 0.5 / math.sqrt(0.25 + 0.25 * cotan * cotan)
                    cos = sin * cotan
                else:
                    tan = sdiag[k] / r[k, k]
                    cos = 0.5 / math.sqrt(0.25 + 0.25 * tan * tan)
                    sin = cos * tan
                r[k, k] = cos * r[k, k] + sin * sdiag[k]
                temp = cos * wa[k] + sin * qtbpj
                qtbpj = -sin * wa[k] + cos * qtbpj
                wa[k] = temp
                for i in range(k + 1, n):
                    temp = cos * r[k, i] + sin * sdiag[i]
                    sdiag[i] = -sin * r[k, i] + cos * sdiag[i]
                    r[k, i] = temp
        sdiag[j] = r[j, j]
        r[j, j] = x[j]
    nsing = n
    for j in range(n):
        if sdiag[j] == 0.0 and nsing == n:
            nsing = j
        if nsing < n:
            wa[j] = 0.0
    for k in range(nsing):
        j = nsing - 1 - k
        total = 0.0
        for i in range(j + 1, nsing):
            total += r[j, i] * wa[i]
        wa[j] = (wa[j] - total) / sdiag[j]
    for j in range(n):
        x[ipvt[j]] = wa[j]


@njit(cache=True)
def _lmpar(r, ipvt, diag, qtb, delta, par, x, sdiag, wa1, wa2):
    """MINPACK's ``lmpar``: the Levenberg-Marquardt parameter for the trust radius ``delta``;
    returns it, ``x`` the step."""
    n = diag.size
    nsing = n
    for j in range(n):
        wa1[j] = qtb[j]
        if r[j, j] == 0.0 and nsing == n:
            nsing = j
        if nsing < n:
            wa1[j] = 0.0
    for k in range(nsing):
        j = nsing - 1 - k
        wa1[j] /= r[j, j]
        temp = wa1[j]
        for i in range(j):
            wa1[i] -= r[j, i] * temp
    for j in range(n):
        x[ipvt[j]] = wa1[j]
    iteration = 0
    for j in range(n):
        wa2[j] = diag[j] * x[j]
    dxnorm = _enorm(wa2, 0, n)
    fp = dxnorm - delta
    if fp <= 0.1 * delta:
        return 0.0
    parl = 0.0
    if nsing >= n:
        for j in range(n):
            lj = ipvt[j]
            wa1[j] = diag[lj] * (wa2[lj] / dxnorm)
        for j in range(n):
            total = 0.0
            for i in range(j):
                total += r[j, i] * wa1[i]
            wa1[j] = (wa1[j] - total) / r[j, j]
        temp = _enorm(wa1, 0, n)
        parl = ((fp / delta) / temp) / temp
    for j in range(n):
        total = 0.0
        for i in range(j + 1):
            total += r[j, i] * qtb[i]
        wa1[j] = total / diag[ipvt[j]]
    gnorm = _enorm(wa1, 0, n)
    paru = gnorm / delta
    if paru == 0.0:
        paru = _DWARF / min(delta, 0.1)
    par = max(par, parl)
    par = min(par, paru)
    if par == 0.0:
        par = gnorm / dxnorm
    while True:
        iteration += 1
        if par == 0.0:
            par = max(_DWARF, 0.001 * paru)
        temp = math.sqrt(par)
        for j in range(n):
            wa1[j] = temp * diag[j]
        _qrsolv(r, ipvt, wa1, qtb, x, sdiag, wa2)
        for j in range(n):
            wa2[j] = diag[j] * x[j]
        dxnorm = _enorm(wa2, 0, n)
        temp = fp
        fp = dxnorm - delta
        if abs(fp) <= 0.1 * delta or (parl == 0.0 and fp <= temp and temp < 0.0) \
                or iteration == 10:
            return par
        for j in range(n):
            lj = ipvt[j]
            wa1[j] = diag[lj] * (wa2[lj] / dxnorm)
        for j in range(n):
            wa1[j] /= sdiag[j]
            temp = wa1[j]
            for i in range(j + 1, n):
                wa1[i] -= r[j, i] * temp
        temp = _enorm(wa1, 0, n)
        parc = ((fp / delta) / temp) / temp
        if fp > 0.0:
            parl = max(parl, par)
        if fp < 0.0:
            paru = min(paru, par)
        par = max(parl, par + parc)


@njit(cache=True)
def lmder(tau, y, start, ftol, xtol, gtol, maxfev, factor):
    """Least-squares parameters of :func:`model_and_jacobian` to ``y`` from ``start``:
    MINPACK's ``lmder`` with ``mode=1`` (module docstring). Returns ``(x, info, nfev)``,
    ``info`` MINPACK's (1-4 converged, 5 ``maxfev`` evaluations, 6-8 tolerances too small)."""
    m = y.size
    n = start.size
    x = start.copy()
    fvec = np.empty(m)
    fjac = np.empty((n, m))
    trial_value = np.empty(m)
    trial_jac = np.empty((n, m))
    jac = np.empty((n, m))
    wa4 = np.empty(m)
    diag = np.zeros(n)
    qtf = np.zeros(n)
    wa1 = np.zeros(n)
    wa2 = np.zeros(n)
    wa3 = np.zeros(n)
    ipvt = np.zeros(n, dtype=np.int64)
    dots = np.zeros(n)
    acc = np.zeros((n, 4))
    model_and_jacobian(x, tau, fvec, jac)
    for i in range(m):
        fvec[i] -= y[i]
    nfev = 1
    fnorm = _enorm(fvec, 0, m)
    par = 0.0
    iteration = 1
    delta = 0.0
    xnorm = 0.0
    info = 0
    while True:
        for j in range(n):
            for i in range(m):
                fjac[j, i] = jac[j, i]
        _qrfac(fjac, ipvt, wa1, wa2, wa3, dots, acc)
        if iteration == 1:
            for j in range(n):
                diag[j] = wa2[j] if wa2[j] != 0.0 else 1.0
                wa3[j] = diag[j] * x[j]
            xnorm = _enorm(wa3, 0, n)
            delta = factor * xnorm
            if delta == 0.0:
                delta = factor
        for i in range(m):
            wa4[i] = fvec[i]
        for j in range(n):
            if fjac[j, j] != 0.0:
                temp = -_dot(fjac[j], wa4, j, m) / fjac[j, j]
                for i in range(j, m):
                    wa4[i] += fjac[j, i] * temp
            fjac[j, j] = wa1[j]
            qtf[j] = wa4[j]
        gnorm = 0.0
        if fnorm != 0.0:
            for j in range(n):
                lj = ipvt[j]
                if wa2[lj] != 0.0:
                    total = 0.0
                    for i in range(j + 1):
                        total += fjac[j, i] * (qtf[i] / fnorm)
                    gnorm = max(gnorm, abs(total / wa2[lj]))
        if gnorm <= gtol:
            info = 4
        if info != 0:
            break
        for j in range(n):
            diag[j] = max(diag[j], wa2[j])
        while True:
            par = _lmpar(fjac, ipvt, diag, qtf, delta, par, wa1, wa2, wa3, wa4)
            for j in range(n):
                wa1[j] = -wa1[j]
                wa2[j] = x[j] + wa1[j]
                wa3[j] = diag[j] * wa1[j]
            pnorm = _enorm(wa3, 0, n)
            if iteration == 1:
                delta = min(delta, pnorm)
            model_and_jacobian(wa2, tau, trial_value, trial_jac)
            for i in range(m):
                wa4[i] = trial_value[i] - y[i]
            nfev += 1
            fnorm1 = _enorm(wa4, 0, m)
            actred = -1.0
            if 0.1 * fnorm1 < fnorm:
                actred = 1.0 - (fnorm1 / fnorm) ** 2
            for j in range(n):
                wa3[j] = 0.0
                temp = wa1[ipvt[j]]
                for i in range(j + 1):
                    wa3[i] += fjac[j, i] * temp
            temp1 = _enorm(wa3, 0, n) / fnorm
            temp2 = (math.sqrt(par) * pnorm) / fnorm
            prered = temp1 * temp1 + temp2 * temp2 / 0.5
            dirder = -(temp1 * temp1 + temp2 * temp2)
            ratio = 0.0
            if prered != 0.0:
                ratio = actred / prered
            if ratio <= 0.25:
                if actred >= 0.0:
                    temp = 0.5
                else:
                    temp = 0.5 * dirder / (dirder + 0.5 * actred)
                if 0.1 * fnorm1 >= fnorm or temp < 0.1:
                    temp = 0.1
                delta = temp * min(delta, pnorm / 0.1)
                par = par / temp
            elif par == 0.0 or ratio >= 0.75:
                delta = pnorm / 0.5
                par = 0.5 * par
            if ratio >= 1e-4:
                for j in range(n):
                    x[j] = wa2[j]
                    wa2[j] = diag[j] * x[j]
                for i in range(m):
                    fvec[i] = wa4[i]
                for j in range(n):
                    for i in range(m):
                        jac[j, i] = trial_jac[j, i]
                xnorm = _enorm(wa2, 0, n)
                fnorm = fnorm1
                iteration += 1
            if abs(actred) <= ftol and prered <= ftol and 0.5 * ratio <= 1.0:
                info = 1
            if delta <= xtol * xnorm:
                info = 2
            if abs(actred) <= ftol and prered <= ftol and 0.5 * ratio <= 1.0 and info == 2:
                info = 3
            if info != 0:
                return x, info, nfev
            if nfev >= maxfev:
                info = 5
            if abs(actred) <= _EPSMCH and prered <= _EPSMCH and 0.5 * ratio <= 1.0:
                info = 6
            if delta <= _EPSMCH * xnorm:
                info = 7
            if gnorm <= _EPSMCH:
                info = 8
            if info != 0:
                return x, info, nfev
            if ratio >= 1e-4:
                break
    return x, info, nfev
