// Numbers as the per-point CSV writes them (apps/README.md, "Per-point CSV"): printf's
// "%.<digits>g" in the C locale, from the exact binary value of the double, rounded half to
// even, as std::to_chars with a precision does. The page holds the doubles themselves
// (viewer_data.js), so a clicked point shows the CSV's own characters.

const view = new DataView(new ArrayBuffer(8));

// The exact decimal digits of |x| (x finite, non-zero) and the power of ten of the last one:
// |x| = digits × 10^exp10.
function exactDecimal(x) {
  view.setFloat64(0, x);
  const hi = view.getUint32(0), lo = view.getUint32(4);
  const biased = (hi >>> 20) & 0x7ff;
  let mantissa = (BigInt(hi & 0xfffff) << 32n) | BigInt(lo);
  let exp2;
  if (biased === 0) {
    exp2 = -1074;
  } else {
    mantissa |= 1n << 52n;
    exp2 = biased - 1075;
  }
  if (exp2 >= 0) return {digits: (mantissa << BigInt(exp2)).toString(), exp10: 0};
  // m / 2^k = m · 5^k / 10^k
  return {digits: (mantissa * 5n ** BigInt(-exp2)).toString(), exp10: exp2};
}

// printf("%.<precision>g", x) for a finite x.
export function formatG(x, precision) {
  if (!Number.isFinite(x)) return Number.isNaN(x) ? 'nan' : x > 0 ? 'inf' : '-inf';
  const sign = x < 0 || Object.is(x, -0) ? '-' : '';
  if (x === 0) return sign + '0';
  const p = Math.max(1, precision);
  let {digits, exp10} = exactDecimal(Math.abs(x));
  // Drop the exact expansion's trailing zeros (they change neither rounding nor value).
  let end = digits.length;
  while (end > 1 && digits[end - 1] === '0') --end;
  exp10 += digits.length - end;
  digits = digits.slice(0, end);
  // The decimal exponent of the leading digit.
  let lead = digits.length - 1 + exp10;
  if (digits.length > p) {
    const rest = digits.slice(p);
    let head = digits.slice(0, p);
    const first = rest.charCodeAt(0) - 48;
    const beyond = /[1-9]/.test(rest.slice(1));
    const odd = (head.charCodeAt(p - 1) - 48) % 2 === 1;
    if (first > 5 || (first === 5 && (beyond || odd))) {
      const up = (BigInt(head) + 1n).toString();
      if (up.length > p) {
        head = up.slice(0, p);
        lead += 1;
      } else {
        head = up;
      }
    }
    digits = head;
  }
  // %g: exponent form when the exponent is below -4 or at least the precision.
  if (lead < -4 || lead >= p) {
    let mant = digits[0];
    const frac = digits.slice(1).replace(/0+$/, '');
    if (frac) mant += '.' + frac;
    const e = Math.abs(lead);
    return sign + mant + 'e' + (lead < 0 ? '-' : '+') + (e < 10 ? '0' : '') + e;
  }
  let text;
  if (lead >= 0) {
    const intLen = lead + 1;
    const padded = digits.length < intLen ? digits + '0'.repeat(intLen - digits.length) : digits;
    const intPart = padded.slice(0, intLen);
    const frac = padded.slice(intLen).replace(/0+$/, '');
    text = frac ? intPart + '.' + frac : intPart;
  } else {
    const frac = ('0'.repeat(-lead - 1) + digits).replace(/0+$/, '');
    text = '0.' + frac;
  }
  return sign + text;
}
