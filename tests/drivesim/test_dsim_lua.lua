-- test_dsim_lua.lua — the Lua face of the drive simulator's additions of
-- issue 11/12: attach{plant = m2} and sim:pose(), sim:axis's states,
-- sdo_late through sim:inject, and the protection objects read back with
-- their types through bus:sdo_read. Run by ctest through prsh.
local kit = dofile(arg[0]:match("^(.-tests)/[^/]+/[^/]+$") .. "/testkit.lua")("test_dsim_lua.lua")
local check, err_of = kit.check, kit.err_of

local m = prs.model()
local built = prs.model{L = m.params.L + 0.001}
local bus = prs.can.open("virtual")
local sim = prs.drivesim.attach(bus, {nodes = {1, 2, 3}, model = m, plant = built})
local s = {sim:axis(1).s, sim:axis(2).s, sim:axis(3).s}
local truth, fk = sim:pose(), m:fk(s)
check(math.abs(truth.pz - built:fk(s).pz) < 1e-12, "sim:pose() is the plant's FK at the true sliders")
check(math.abs(truth.pz - fk.pz) > 1e-4, ("plant differs from the model by %g m"):format(truth.pz - fk.pz))
local e = err_of(prs.drivesim.attach, bus, {nodes = {4}, plant = 3})
check(e and e:find("plant must be a prs.model", 1, true), "plant = 3: " .. tostring(e))
check(sim:axis(1).state == "switch_on_disabled" and sim:axis(1).nmt == "pre-operational", "axis states " .. tostring(sim:axis(1).state))

-- the protection objects, typed
check(bus:sdo_read(1, 0x6007, 0, "i16") == 3, "0x6007 default")
check(bus:sdo_read(1, 0x1029, 1, "u8") == 0, "0x1029:1 default")
check(bus:sdo_read(1, 0x1400, 5, "u16") == 0, "0x1400:5 default")
bus:sdo_write(1, 0x607D, 1, -3850, "i32")
bus:sdo_write(1, 0x607D, 2, 3850, "i32")
check(bus:sdo_read(1, 0x607D, 2, "i32") == 3850, "0x607D:2 read back")
e = err_of(bus.sdo_write, bus, 1, 0x6007, 0, 7, "i16")
check(e and e:find("06090030", 1, true), "0x6007 = 7: " .. tostring(e))

-- sdo_late: the write applies, the answer comes after the master gave up
sim:inject(2, "sdo_late", 500)
e = err_of(bus.sdo_write, bus, 2, 0x6081, 0, 1234, "u32")
check(e and e:find("node 2", 1, true), "a write answered 500 ms late fails on the master's side: " .. tostring(e))
bus:sleep(1)
sim:inject(2, "clear")
bus:sleep(0.1)
local ok, v = pcall(bus.sdo_read, bus, 2, 0x6081, 0, "u32")
check(ok and v == 1234, "the late write was applied: " .. tostring(v))
e = err_of(sim.inject, sim, 2, "sdo_early")
check(e and e:find("sdo_late", 1, true), "unknown fault lists sdo_late: " .. tostring(e))

kit.done()
