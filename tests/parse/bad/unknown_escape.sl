color f()
{
    return texture("C:\textures\wood.png", S, T);
}
