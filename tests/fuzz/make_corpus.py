#!/usr/bin/env python3
"""Writes the fuzzer's seed corpus (tests/fuzz/seeds/fuzz_scip_decoder/): real-format SCIP 2.0 replies built by the
reference page's rules. The first byte of each file is the fuzz target's mode byte (0x07: decode
into a Scan, DMIN 23, DMAX 60000)."""
import os

HERE = os.path.dirname(os.path.abspath(__file__))


def cs(s):
    return chr((sum(s.encode('latin1')) & 0x3f) + 0x30)


def enc(v, w):
    out = ''
    for _ in range(w):
        out = chr((v & 0x3f) + 0x30) + out
        v >>= 6
    return out


def data_reply(echo, ts, data, eol='\n'):
    o = echo + eol + '99b' + eol + enc(ts, 4) + cs(enc(ts, 4)) + eol
    for p in range(0, len(data), 64):
        c = data[p:p + 64]
        o += c + cs(c) + eol
    return o + eol


def param(kv):
    return kv + ';' + cs(kv)


def reply(echo, status, lines=(), eol='\n'):
    return echo + eol + status + cs(status) + eol + ''.join(l + eol for l in lines) + eol


md = ''.join(enc(100 + i * 17 % 30000, 3) for i in range(1081))
me = ''.join(enc(100 + i * 17 % 30000, 3) + enc(i * 5, 3) for i in range(1081))
PP = ['MODL:UTM-30LX-EW', 'DMIN:23', 'DMAX:60000', 'ARES:1440', 'AMIN:0', 'AMAX:1080',
      'AFRT:540', 'SCAN:2400']
II = ['MODL:UTM-30LX-EW', 'LASR:ON', 'SCSP:2400', 'MESM:Measuring by Normal Mode',
      'SBPS:Ethernet 100 [Mbps]', 'TIME:4SAF', 'STAT:Stable 000 no error.']
FILES = {
    'md_golden': 'MD0000000200001\n00P\n\nMD0000000200000\n99b\nm2@0?\n0CB1Dh00Gi\n\n',
    'me_golden': 'ME0540054000001\n00P\n\nME0540054000000\n99b\nm2@0?\n0CB1DhB\n\n',
    'tm_sequence': reply('TM0;F0001', '00') + 'TM1;F0002\n00P\n4SAF>\n\n' + reply('TM2;F0003', '00'),
    'unknown_command': 'XX\n0Ee\n\n',
    'vv_capture': 'VV\n00P\nVEND:Hokuyo Automatic Co.,Ltd.;[\nPROD:SOKUIKI Sensor '
                  'URG-04LX-UG01(Simple-URG);[\nFIRM:3.4.03(17/Dec./2012);T\nPROT:SCIP 2.0;N\n'
                  'SERI:H1510998;V\n\n',
    'pp_utm': reply('PP', '00', [param(x) for x in PP]),
    'ii_utm': reply('II;F0009', '00', [param(x) for x in II]),
    'md_full': reply('MD0000108001000;F0010', '00') +
               data_reply('MD0000108001000;F0010', 16000000, md),
    'me_full_crlf': data_reply('ME0000108001000', 777, me, '\r\n'),
    'nd_multi_echo': data_reply('ND0000000200000', 9,
                                enc(1000, 3) + enc(2000, 3) + '&' + enc(2100, 3) + '&' +
                                enc(2200, 3) + enc(3000, 3) + '&' + enc(3100, 3)),
    'abnormal_and_reboot': reply('QT;F0020', '0L') + reply('RB;F0021', '01') +
                           reply('RB;F0022', '00'),
    'garbage_then_scan': '\x00\xff noise\nMD00\n' +
                         data_reply('MD0000000200000', 5, enc(1234, 3) + enc(5432, 3) + enc(23, 3)),
}

if __name__ == '__main__':
    os.makedirs(os.path.join(HERE, 'seeds', 'fuzz_scip_decoder'), exist_ok=True)
    for name, text in FILES.items():
        with open(os.path.join(HERE, 'seeds', 'fuzz_scip_decoder', name), 'wb') as f:
            f.write(b'\x07' + text.encode('latin1'))
