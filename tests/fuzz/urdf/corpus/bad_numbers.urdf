<robot name="bad">
  <link name="a"><collision><geometry><cylinder radius="nan" length="abc"/></geometry></collision></link>
  <link name="b"><collision><geometry><sphere radius="0,06"/></geometry></collision></link>
  <link name="c"><collision><origin xyz="1e400 0 0"/><geometry><box size="-1 1 1"/></geometry></collision></link>
  <joint name="j" type="floating"><parent link="a"/><child link="b"/></joint>
  <joint name="k" type="revolute"><parent link="b"/><child link="c"/><limit lower="1" upper="-1"/></joint>
</robot>
