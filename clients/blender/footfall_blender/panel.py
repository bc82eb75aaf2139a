"""The Footfall tab of the 3D view's sidebar (N)."""

import bpy


class FOOTFALL_UL_feet(bpy.types.UIList):
    def draw_item(self, context, layout, data, item, icon, active_data, active_property,
                  index=0, flt_flag=0):
        settings = context.scene.footfall
        row = layout.row(align=True)
        row.prop(item, "target", text="", emboss=True)
        if settings.gait == 'CUSTOM':
            row.prop(item, "group", text="")
        elif settings.gait == 'PAIRS':
            row.label(text=f"P{index // 2 + 1}")
        else:
            row.label(text=f"G{index + 1}")


class FOOTFALL_UL_nodes(bpy.types.UIList):
    """The upper body's nodes, a mapping row each: the role (an arm's side,
    a knee's foot), then the object and, for an armature, the bone."""

    def draw_item(self, context, layout, data, item, icon, active_data, active_property,
                  index=0, flt_flag=0):
        row = layout.row(align=True)
        split = row.split(factor=0.35, align=True)
        left = split.row(align=True)
        if item.role == 'ARM':
            left.label(text="Arm")
            left.prop(item, "side", text="")
        elif item.role == 'KNEE':
            left.label(text="Knee")
            left.prop(item, "foot", text="Foot")
        else:
            left.label(text=item.bl_rna.properties["role"].enum_items[item.role].name)
        right = split.row(align=True)
        right.prop(item, "target", text="", emboss=True)
        if item.target is not None and item.target.type == 'ARMATURE':
            right.prop_search(item, "bone", item.target.pose, "bones", text="")


class FOOTFALL_PT_walk(bpy.types.Panel):
    bl_label = "Footfall"
    bl_idname = "FOOTFALL_PT_walk"
    bl_space_type = 'VIEW_3D'
    bl_region_type = 'UI'
    bl_category = "Footfall"

    def draw(self, context):
        settings = context.scene.footfall
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False

        box = layout.box()
        box.label(text="Terrain", icon='MESH_GRID')
        box.prop(settings, "terrain")
        box.prop(settings, "separation")

        box = layout.box()
        box.label(text="Character", icon='ARMATURE_DATA')
        box.prop(settings, "body")
        box.prop(settings, "forward_axis")
        box.prop(settings, "body_mode", text="Body mode")
        box.prop(settings, "gait")
        row = box.row()
        row.template_list("FOOTFALL_UL_feet", "", settings, "feet", settings, "foot_index",
                          rows=3)
        column = row.column(align=True)
        column.operator("footfall.add_selected", icon='ADD', text="")
        column.operator("footfall.remove_foot", icon='REMOVE', text="")
        column.separator()
        column.operator("footfall.move_foot", icon='TRIA_UP', text="").direction = 'UP'
        column.operator("footfall.move_foot", icon='TRIA_DOWN', text="").direction = 'DOWN'
        box.operator("footfall.add_selected", icon='RESTRICT_SELECT_OFF')

        box = layout.box()
        box.label(text="Upper body", icon='OUTLINER_OB_ARMATURE')
        row = box.row()
        if settings.nodes:
            row.template_list("FOOTFALL_UL_nodes", "", settings, "nodes", settings,
                              "node_index", rows=3)
        else:
            row.label(text="No nodes: the walk keys the feet and the body")
        column = row.column(align=True)
        column.operator_menu_enum("footfall.add_node", "kind", icon='ADD', text="")
        column.operator("footfall.remove_node", icon='REMOVE', text="")

        box = layout.box()
        box.label(text="Walk", icon='MOD_DYNAMICPAINT')
        box.prop(settings, "steps")
        box.prop(settings, "frames_per_step")
        box.prop(settings, "use_scene_start")
        row = box.row()
        row.enabled = not settings.use_scene_start
        row.prop(settings, "start_frame")
        box.prop(settings, "set_frame_range")
        box.prop(settings, "step_length")
        box.prop(settings, "step_height")
        box.prop(settings, "turn")

        box = layout.box()
        box.label(text="Engine", icon='NETWORK_DRIVE')
        box.prop(settings, "mode", text="")
        if settings.mode == 'FARM':
            box.prop(settings, "endpoint")
            box.prop(settings, "timeout")
            box.prop(settings, "retries")
        else:
            box.prop(settings, "command")

        column = layout.column(align=True)
        column.scale_y = 1.4
        column.operator("footfall.generate", icon='PLAY')
        row = layout.row(align=True)
        row.operator("footfall.snap", icon='SNAP_ON')
        row.operator("footfall.clear", icon='X')
        if settings.last_result:
            layout.label(text=settings.last_result, icon='INFO')


CLASSES = (FOOTFALL_UL_feet, FOOTFALL_UL_nodes, FOOTFALL_PT_walk)


# Blender's own pair: registers in order, unregisters in reverse.
register, unregister = bpy.utils.register_classes_factory(CLASSES)
