"""The worst-case stack analysis (tricept/bench/stack.py) on handmade call graphs and handmade
compiler and disassembler output: no toolchain needed. Its results on the Cortex-M4F build are
tested in tests/bench/test_mcu.py."""

from __future__ import annotations

from tricept.bench import stack
from tricept.bench.stack import INDIRECT, Function, analyze


def _graph(*functions: Function) -> dict[str, Function]:
    return {f.name: f for f in functions}


def test_the_bound_is_the_deepest_sum_of_frames():
    g = _graph(Function("main", 16, callees=("a", "b")), Function("a", 100, callees=("leaf",)),
               Function("b", 40, callees=("c",)), Function("c", 200, callees=("leaf",)), Function("leaf", 8))
    b = analyze(g, ["main", "a", "leaf"])
    assert b["main"].bytes == 16 + 40 + 200 + 8
    assert b["main"].path == ["main", "b", "c", "leaf"] and b["main"].frames == [16, 40, 200, 8]
    assert b["a"].bytes == 108 and b["leaf"].bytes == 8
    assert all(x.flags == [] for x in b.values())


def test_a_shared_callee_is_visited_once_and_counted_on_every_path():
    # a diamond repeated 20 times: 2^20 paths, one visit per function
    g = {}
    for i in range(20):
        g[f"n{i}"] = Function(f"n{i}", 4, callees=(f"l{i}", f"r{i}"))
        g[f"l{i}"] = Function(f"l{i}", 1, callees=(f"n{i + 1}",))
        g[f"r{i}"] = Function(f"r{i}", 2, callees=(f"n{i + 1}",))
    g["n20"] = Function("n20", 0)
    assert analyze(g, ["n0"])["n0"].bytes == 20 * (4 + 2)


def test_recursion_is_flagged_unbounded():
    g = _graph(Function("top", 8, callees=("walk", "leaf")), Function("walk", 32, callees=("visit",)),
               Function("visit", 16, callees=("walk", "leaf")), Function("leaf", 4),
               Function("self", 8, callees=("self",)))
    b = analyze(g, ["top", "leaf", "self"])
    assert b["top"].bytes is None
    assert b["top"].recursion == [["walk", "visit", "walk"]]
    assert any(f.startswith("recursion: walk -> visit -> walk") for f in b["top"].flags)
    assert b["leaf"].bytes == 4 and b["leaf"].recursion == []
    assert b["self"].bytes is None and b["self"].recursion == [["self", "self"]]


def test_unknown_callees_are_listed_with_the_assumed_bound():
    g = _graph(Function("f", 24, callees=("sinf", "g")), Function("g", 8), Function("sinf"))
    b = analyze(g, ["f"], unknown_bound=300)
    assert b["f"].bytes == 24 + 300 and b["f"].path == ["f", "sinf"]
    assert b["f"].unknown == ["sinf"]
    # absent from the graph altogether: the same
    assert analyze(_graph(Function("h", 4, callees=("nowhere",))), ["h"])["h"].unknown == ["nowhere"]


def test_dynamic_frames_and_indirect_calls():
    g = _graph(Function("a", 8, callees=("vla",)), Function("vla", 40, "dynamic"),
               Function("b", 8, callees=("bounded",)), Function("bounded", 64, "dynamic,bounded"),
               Function("c", 8, callees=(INDIRECT,)))
    b = analyze(g, ["a", "b", "c"])
    assert b["a"].bytes is None and b["a"].dynamic == ["vla"]
    assert b["b"].bytes == 72 and b["b"].bounded_dynamic == ["bounded"]
    assert b["c"].bytes is None and b["c"].indirect == ["c"]


CI = r'''graph: { title: "/src/dk.c"
node: { title: "/src/dk.c:aberth" label: "aberth\n/src/dk.c:329:12\n360 bytes (static)" }
node: { title: "cos" label: "cos\n/usr/include/newlib/math.h:87:15" shape : ellipse }
edge: { sourcename: "/src/dk.c:aberth" targetname: "cos" label: "/src/dk.c:340:5" }
node: { title: "__aeabi_dmul" label: "__aeabi_dmul\n<built-in>" shape : ellipse }
edge: { sourcename: "/src/dk.c:aberth" targetname: "__aeabi_dmul" }
edge: { sourcename: "/src/dk.c:aberth" targetname: "__aeabi_dmul" }
node: { title: "th_dk_all" label: "th_dk_all\n/src/dk.c:785:11\n16 bytes (static)" }
edge: { sourcename: "th_dk_all" targetname: "/src/dk.c:aberth" label: "/src/dk.c:786:3" }
node: { title: "th_dyn" label: "th_dyn\n/src/dk.c:800:11\n48 bytes (dynamic,bounded)" }
}
'''


def test_parse_ci():
    g = stack.parse_ci(CI, "dk")
    assert g["/src/dk.c:aberth"].frame == 360 and g["/src/dk.c:aberth"].label == "aberth"
    assert g["/src/dk.c:aberth"].callees == ("cos", "__aeabi_dmul")
    assert g["cos"].frame is None and g["th_dk_all"].callees == ("/src/dk.c:aberth",)
    assert g["th_dyn"].qualifier == "dynamic,bounded" and g["th_dyn"].frame == 48
    lib = {"cos": Function("cos", 24, "library", ("__kernel",)), "__kernel": Function("__kernel", 600, "library"),
           "__aeabi_dmul": Function("__aeabi_dmul", 16, "library")}
    b = analyze(stack.complete_graph(g, lib), ["th_dk_all"])["th_dk_all"]
    assert b.bytes == 16 + 360 + 24 + 600 and b.path == ["th_dk_all", "aberth", "cos", "__kernel"]


OBJDUMP = '''
s_sin.o:     file format elf32-littlearm

SYMBOL TABLE:
00000000 l    d  .text.sin	00000000 .text.sin
00000000 g     F .text.sin	00000060 sin
00000000 l     F .text.helper	00000010 helper

Disassembly of section .text.sin:

00000000 <sin>:
   0:	b530      	push	{r4, r5, lr}
   2:	ed2d 8b02 	vpush	{d8}
   6:	b085      	sub	sp, #20
   8:	f7ff fffe 	bl	0 <__ieee754_rem_pio2>
			8: R_ARM_THM_CALL	__ieee754_rem_pio2
   c:	f7ff fffe 	bl	0 <helper>
			c: R_ARM_THM_CALL	helper
  10:	b005      	add	sp, #20
  12:	bd30      	pop	{r4, r5, pc}

00000014 <helper>:
  14:	f84d ed08 	str.w	lr, [sp, #-8]!
  18:	f7ff bffe 	b.w	0 <__aeabi_dmul>
			18: R_ARM_THM_JUMP24	__aeabi_dmul

00000020 <falls>:
  20:	b510      	push	{r4, lr}
  22:	ebad 0d03 	sub.w	sp, sp, r3
  24:	bf00      	nop

00000028 <next>:
  28:	4770      	bx	lr
  2a:	bf00      	nop
'''


def test_parse_objdump():
    f = stack.parse_objdump(OBJDUMP, "libm.a")
    assert f["sin"].frame == 12 + 8 + 20
    assert f["sin"].callees == ("__ieee754_rem_pio2", "libm.a(s_sin.o):helper")
    h = f["libm.a(s_sin.o):helper"]
    assert h.frame == 8 and h.callees == ("__aeabi_dmul",) and h.label == "helper"
    # sp lowered by a register: dynamic; no return before the next function: it runs into it
    assert f["falls"].qualifier == "dynamic" and f["falls"].callees == ("next",)
    assert f["next"].frame == 0 and f["next"].callees == ()


def test_sp_decrements():
    assert stack.sp_decrement("push.w", "{r4, r5, r6, r7, r8, r9, sl, fp, lr}") == 36
    assert stack.sp_decrement("stmdb", "sp!, {r4, r5, r6, lr}") == 16
    assert stack.sp_decrement("vpush", "{d8-d15}") == 64
    assert stack.sp_decrement("vpush", "{s16-s19}") == 16
    assert stack.sp_decrement("sub.w", "sp, sp, #1184") == 1184
    assert stack.sp_decrement("subw", "sp, sp, #1028") == 1028
    assert stack.sp_decrement("sub", "sp, #60") == 60
    assert stack.sp_decrement("strd", "r4, r5, [sp, #-16]!") == 16
    assert stack.sp_decrement("sub", "sp, sp, r3") is None
    assert stack.sp_decrement("sub", "r0, sp, #8") == 0
    assert stack.sp_decrement("add", "sp, #20") == 0
    assert stack.sp_decrement("str", "r0, [sp, #4]") == 0


def test_public_functions_come_from_the_headers(tmp_path):
    (tmp_path / "th_x.h").write_text("th_status th_x_init(int a);\nint th_x_count(void);\nstatic int helper(void);\n"
                                     "#define th_not_a_function(a) (a)\n")
    assert stack.public_functions(tmp_path) == ["th_x_init", "th_x_count"]
