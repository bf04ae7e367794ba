"""The CAN contract in Python: AUTOSAR CRC-8 (SAE J1850), E2E profile 1 with DataIDMode BOTH and the CRC at
byte 0, and the DBC's message layouts (docs/can-contract.md). Shared by the controller SDK and the stand-in
actuator; both are written from the contract documents and the DBC, not from finhil's C++ code."""


def crc8_sae_j1850(data, start=0xFF, first_call=True):
    """AUTOSAR Crc_CalculateCRC8 (SAE J1850: poly 0x1D, init 0xFF, final XOR 0xFF)."""
    crc = 0xFF if first_call else (start ^ 0xFF)
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


def e2e_p01_crc(data_id, payload):
    """E2E profile 1, DataIDMode BOTH, CRC at byte 0, counter in bits 8..11 (the AUTOSAR call sequence)."""
    crc = crc8_sae_j1850(bytes([data_id & 0xFF, data_id >> 8]), 0xFF, first_call=False)
    crc = crc8_sae_j1850(payload[1:], crc, first_call=False)
    return crc ^ 0xFF


assert crc8_sae_j1850(b"123456789") == 0x4B, "CRC-8 SAE J1850 check value"


class Layout:
    """Signal layout of one DBC message, read with canmatrix; packing is our own (Intel byte order only)."""

    def __init__(self, frame):
        self.name = frame.name
        self.id = frame.arbitration_id.id
        self.dlc = frame.size
        self.data_id = int(frame.attributes.get("E2EDataId", 0)) or None
        self.sig = {}
        for s in frame.signals:
            if not s.is_little_endian:
                raise SystemExit(f"finhil_contract: {frame.name}.{s.name} is big endian; this packer is Intel only")
            self.sig[s.name] = (int(s.start_bit), int(s.size), bool(s.is_signed), float(s.factor),
                                float(s.offset), float(s.min), float(s.max))
        self.crc_sig = next((n for n in self.sig if n.endswith("_Crc")), None)
        self.ctr_sig = next((n for n in self.sig if n.endswith("_Counter")), None)
        self.ctr_start = self.sig[self.ctr_sig][0] if self.ctr_sig else 0
        # (name, start, mask, 1/factor, offset, lo, hi) of every data signal, for the fast packer
        self.fields = [(n, st, (1 << sz) - 1, 1.0 / f, o, lo, hi)
                       for n, (st, sz, _sg, f, o, lo, hi) in self.sig.items() if n not in (self.crc_sig, self.ctr_sig)]

    def pack(self, values, counter=None):
        """Physical values -> bytes: round half away from zero, clamp to the DBC range, Intel packing, then the
        E2E counter and CRC (profile 1)."""
        word = ((counter or 0) % 15) << self.ctr_start if self.ctr_sig else 0
        get = values.get
        for name, start, mask, inv_f, offset, lo, hi in self.fields:
            phys = get(name, 0.0)
            if phys < lo:
                phys = lo
            elif phys > hi:
                phys = hi
            x = (phys - offset) * inv_f
            raw = int(x + 0.5) if x >= 0 else -int(-x + 0.5)
            word |= (raw & mask) << start
        data = bytearray(word.to_bytes(self.dlc, "little"))
        if self.data_id is not None:
            data[0] = e2e_p01_crc(self.data_id, data)
        return data

    def unpack(self, data):
        word = int.from_bytes(bytes(data[: self.dlc]), "little")
        out = {}
        for name, (start, size, signed, factor, offset, _lo, _hi) in self.sig.items():
            raw = (word >> start) & ((1 << size) - 1)
            if signed and raw & (1 << (size - 1)):
                raw -= 1 << size
            out[name] = raw if name in (self.crc_sig, self.ctr_sig) else raw * factor + offset
        return out


def load_layouts(dbc_path):
    """Every message of the DBC file as a Layout, by name (canmatrix reads the file)."""
    import canmatrix.formats  # the callers check that canmatrix is installed (they skip with 77 otherwise)
    db = next(iter(canmatrix.formats.loadp(dbc_path).values()))
    return {f.name: Layout(f) for f in db.frames}
